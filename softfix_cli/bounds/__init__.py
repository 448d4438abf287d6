"""Certified lower bounds on escape energy: the exact geometry a proof rests on (`geometry`), the
cells of a rigid object's configuration space (`cells`), the branch and bound over them
(`search`), and one frame's bound with its tolerance (`frame`)."""
