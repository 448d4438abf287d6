"""Certified lower bounds on escape energy (issue 34): cells, exclusion, bottleneck search."""
