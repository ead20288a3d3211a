"""CAN bus logs: frames from Vector ASC, BLF and ASAM MDF 4 bus logging, and their vectorised DBC
decoding (frames, dbc_bits) into a Recording; CAN FD and multiplexed signals included; the
inspection of a log with or without DBCs (log_inspection)."""
