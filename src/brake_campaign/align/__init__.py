"""Putting the measuring rim on the Autobox clock: sync-pulse edges and the clock fit (sync), and
the anti-alias filter used when resampling (antialias)."""
