"""CAN bus logs: frames from Vector ASC, BLF and ASAM MDF 4 bus logging, and their vectorised DBC
decoding (frames, dbc_bits) into a Recording."""
