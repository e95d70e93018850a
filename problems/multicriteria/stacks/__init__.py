"""The shipped multi-criteria stacks (``multicriteria/<file stem>``)."""
