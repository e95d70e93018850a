"""Itinerary with mandatory nodes (thesis ch. 3-4)."""
