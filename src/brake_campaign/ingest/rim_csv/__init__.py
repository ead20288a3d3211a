"""The Kistler measuring rim's CSV export: byte-level checks (text), preamble and column plan
(header), the compiled number parse (numbers) and the reader (reader)."""
