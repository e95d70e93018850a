"""The itinerary's files: instances and missions (:mod:`.io`), graph files
(:mod:`.graph_formats`) and strict JSON (:mod:`.json_files`); road maps are read by
:mod:`maneuver.problems.itinerary.maps`.
"""
