"""DTNU file formats, one module each: our JSON, the thesis benchmark text, and the
interval text format of Cimatti, Micheli and Roveri (AAAI-16).  Use
:func:`maneuver.problems.dtnu.io.read_dtnus` to read any of them by file."""
