"""MDF files of the Autobox (ASAM MDF 4): the read-only open and block check (structure), channels
and masters (contents), the reader that returns a Recording, and its inspector."""
