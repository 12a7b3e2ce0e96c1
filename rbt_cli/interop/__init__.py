"""Interoperability: trees to and from BehaviorTree.CPP v4 XML, and pictures of trees.

- :mod:`rbt_cli.interop.btcpp`: export an instantiated plan as BT.CPP v4 XML; import the BT.CPP subset
  back into LTM JSON documents (checked with the LTM validator before anything is written);
- :mod:`rbt_cli.interop.dot`: graphviz DOT text with the paper's symbols, coloured by the node statuses
  of one tick of a trace, and SVG/PNG through the ``dot`` binary when it is installed;
- :mod:`rbt_cli.interop.statuses`: per-node status snapshots of a live py_trees tree, and the trace
  records they are read from.

Nothing here imports pybullet; only :mod:`rbt_cli.interop.statuses` touches py_trees objects.
"""
