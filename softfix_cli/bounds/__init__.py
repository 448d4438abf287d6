"""Certified lower bounds on escape energy (issue 34): the exact geometry a proof rests on
(`geometry`) and the search over cells that uses it."""
