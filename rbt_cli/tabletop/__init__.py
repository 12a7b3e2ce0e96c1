"""The tabletop domain: one home for what a tabletop robot can do, shared by the instant world and the
simulator (``rbt_cli.sim``), which are thin worlds that call it.

- ``config``: the tabletop scene (``TabletopConfig``: the table, the robot, containers, regions).
- ``vocabulary``: the names of SPEC §5 (conditions, values, skills, colours) and how they are sensed.
- ``geometry``: footprints, tops and bottoms, container floors.
- ``kinematics``: the Panda's forward and inverse kinematics (numpy, from its URDF's joint origins);
  ``reachmap``: the script computing the reach map from them; ``reach``: the Panda's reach model (the
  map, shipped in the package) and the grasp yaw among the equivalent ones; ``workspace``: what it
  reaches of a scene (the checks).
- ``places``: the one placement planner: a free spot and the hand's yaw there, together (SPEC §6).
- ``layout``: the shipped scene and seeded random layouts.
- ``instant``: the kinematic world of the paper's timing protocol.
- ``kind``: what the two tabletop world kinds share, and the ``instant`` kind.
- ``leaves``: the ``gripper_distance`` stimulus and the ``d({a}) <= d({b})`` guard.
- ``scene``, ``subtasks``, ``tasks``, ``checks``: the scenario checks, run as the kinds' ``scenario``.

No pybullet here.
"""
