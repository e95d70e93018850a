"""Problem definitions shipped with maneuver: one subpackage per problem.

A problem imports another only through the public modules of a problem it declares
in ``depends_on`` (docs/architecture.md, "Problems that build on problems").
"thesis §..." in these packages refers to
K. Osanlou, *Learning off-road maneuver plans for autonomous vehicles*,
PhD thesis, Université PSL (Paris-Dauphine), 2021.
"""
