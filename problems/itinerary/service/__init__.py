"""``maneuver serve``: the online phase of thesis §1.1 as an HTTP service.

Graphs are loaded and their shortest paths warmed once at start; each mission is
then answered at once, off the event loop, by a bounded pool of solve workers.
See docs/service.md.  Needs the ``serve`` extra (fastapi, uvicorn); nothing here is
imported by the rest of maneuver.
"""
