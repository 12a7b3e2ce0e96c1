"""rbt: Reconfigurable Behavior Trees (de la Cruz, Piater, Saveriano) on py_trees and pybullet."""

__version__ = "0.1.0"
