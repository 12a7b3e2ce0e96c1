"""The tabletop world in MuJoCo (``--mode mujoco``): an engine (:mod:`rbt_cli.mujoco.engine`) behind the
seam of :mod:`rbt_cli.sim.engine`, so that the simulator's world, arm controller, skills and sensing
run unchanged in it; the Panda's model made from pybullet_data's (:mod:`rbt_cli.mujoco.model`).

The only place ``mujoco`` is imported, and only by :mod:`rbt_cli.mujoco.engine` and what
:mod:`rbt_cli.mujoco.model` calls, so :mod:`rbt_cli.mujoco.kind` stays importable without it.
"""
