"""The tabletop domain: one home for what a tabletop robot can do, shared by the instant world and the
simulator (``rbt_cli.sim``), which are thin worlds that call it.

- ``vocabulary``: the names of SPEC §5 (conditions, values, skills, colours) and how they are sensed.
- ``geometry``: footprints, tops and bottoms, container floors, free spots.
- ``reach``: the Panda's workspace, the one reach model.
- ``places``: free spots in containers and regions within reach, with room for the fingers.
- ``layout``: the shipped scene and seeded random layouts.
- ``instant``: the kinematic world of the paper's timing protocol.

No pybullet here.
"""
