"""Components reusable across problems: backends, learning, executors."""
