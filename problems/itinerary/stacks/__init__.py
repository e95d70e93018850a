"""Named solver stacks of the itinerary problem (``itinerary/<file stem>``)."""
