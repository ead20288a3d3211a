"""Writers of instrument files in the campaign-folder formats (for the simulator and tests).

One module per format (``writers.mdf4`` ...), imported directly so that using one writer does
not load the libraries of the others. Every writer writes atomically: a temporary file in the
target folder, then ``os.replace``.
"""
