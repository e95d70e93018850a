"""DTNU file formats, one module each: our JSON, the thesis benchmark text, and the
interval text format of Cimatti, Micheli and Roveri (AAAI-16).  Use
:func:`maneuver.problems.dtnu.formats.io.read_dtnus` to read any of them by file
(:mod:`.io` detects the format).

"Thesis" in this package means K. Osanlou, *Learning off-road maneuver plans for
autonomous vehicles*, PhD thesis, Université PSL (Paris-Dauphine), 2021.
"""
