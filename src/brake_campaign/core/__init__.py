"""What every part of brake_campaign stands on: the channel registry (schema, units), channel maps,
the Recording every reader returns, shipped resources, atomic writes, hashing and mask helpers,
and the IIR filters of the per-run path (iir)."""
