"""Worlds: the seam between the tree and a robot. ``base`` is the protocol every world implements and
what a kind of world is; it knows no domain. rbt's own worlds are tabletop worlds: the kinematic one
in ``rbt_cli.tabletop.instant``, the pybullet one in ``rbt_cli.sim``; plugins add more."""
