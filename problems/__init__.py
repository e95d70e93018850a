"""Problem definitions shipped with maneuver: one subpackage per problem."""
