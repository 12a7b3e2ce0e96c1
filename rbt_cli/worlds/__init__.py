"""Worlds: the seam between the tree and a robot. ``base`` is the protocol every world implements;
``tabletop`` the shared vocabulary of pick-and-place worlds; ``instant`` the kinematic world of the
paper's timing protocol. The pybullet world lives in ``rbt_cli.sim``; plugins add more."""
