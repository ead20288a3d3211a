"""MDF files of the Autobox (ASAM MDF 4, and MDF 3 archives): the read-only open and block check
(structure for MDF 4, structure3 for MDF 3), channels and masters (contents), the reader that
returns a Recording, and its inspector."""
