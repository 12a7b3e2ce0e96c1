"""The Long-Term Memory: loading, schema and semantic checks, and the parsed, checked index.

No py_trees and no pybullet here: this package only turns files into a validated :class:`LtmIndex`.
"""
