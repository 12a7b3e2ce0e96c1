"""Behaviour trees: Algorithm 1 (instantiation), the RBT's components, and the baseline BTs. No pybullet."""
