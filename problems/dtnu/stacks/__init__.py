"""Named solver stacks of the DTNU problem (``dtnu/<file stem>``)."""
