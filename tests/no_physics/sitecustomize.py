"""``make test-fast`` puts this folder on PYTHONPATH: in that lane, and in every Python process its tests
start, importing pybullet fails, so a physics test without the ``sim`` marker fails there, naming
itself, instead of making the fast lane slow."""

import sys


class _NoPhysics:
    def find_spec(self, name: str, path: object = None, target: object = None) -> None:
        if name.split(".")[0] in ("pybullet", "pybullet_data"):
            raise ImportError(f"{name}: the fast lane runs no physics; mark the test @pytest.mark.sim")


sys.meta_path.insert(0, _NoPhysics())
