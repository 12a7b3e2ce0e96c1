"""BehaviorTree.CPP v4 XML: export an instantiated plan, import the BT.CPP subset back into LTM JSON.

Export (:func:`export_btcpp`) writes the *instantiated* plan of one task, Algorithm 1's pre- and
postcondition wrappers included, fully inlined into one ``<BehaviorTree ID="task">``: a task reused as a
child is inlined too, because each use binds it differently and BT.CPP node names are static text.
So the XML has exactly the plan's node count, plus the re-tick wrappers described below.

Mapping (rbt -> BT.CPP v4):

=====================  ==========================================================================
sequence / fallback    ``ReactiveSequence`` / ``ReactiveFallback``: rbt's composites are memoryless and
                       re-evaluate from the left every tick; BT.CPP's plain ``Sequence`` / ``Fallback``
                       resume at the running child instead.
parallel               ``Parallel success_count=M failure_count=F``: M = n for ``all``, 1 for ``one``,
                       M for an integer policy; F = 1 for ``all`` and ``one`` (py_trees fails on any
                       failure), n - M + 1 for an integer policy (Table I's counts).
                       BT.CPP's ``Parallel`` never re-ticks a child that has completed until the
                       parallel itself completes -- the trap of py_trees' ``synchronise=True``: under it
                       ``parallel_1`` would stop ticking the execute-subtree slot after its first
                       SUCCESS. So every child of a parallel whose success count is above 1 is wrapped in
                       ``KeepRunningUntilFailure name="re-tick"``: it turns the child's SUCCESS into
                       RUNNING (and resets the child), so the child is ticked again on every tick, and
                       FAILURE still fails the parallel. Exact for ``parallel_1`` (its Emphasizer is
                       always RUNNING, so it never succeeds in either engine); the one difference is that
                       a wrapped parallel can never succeed, where rbt's succeeds on a tick on which
                       enough children succeed together. ``retick=False`` writes the plain ``Parallel``.
inverter               ``Inverter``
retry                  ``RetryUntilSuccessful num_attempts`` (BT.CPP retries within the same tick)
timeout                ``Timeout msec`` -- wall-clock milliseconds in BT.CPP, sim-time seconds in rbt
success_is_failure     ``ForceFailure``;  failure_is_success: ``ForceSuccess``
action / condition     With ``patterns`` (``rbt show -f btcpp`` passes every action and condition
                       pattern of the registry and the world): a leaf whose label fits a pattern is a
                       node of the pattern's type, its placeholders as input ports: ``pick b_box`` fits
                       ``pick {obj}`` and is ``<Pick obj="b_box"/>``. ``<TreeNodesModel>`` declares each
                       type once, an ``<input_port name="obj" type="std::string"/>`` per placeholder and
                       the pattern as BT.CPP metadata, ``<MetadataFields><Metadata
                       rbt_pattern="pick {obj}"/></MetadataFields>``, so a BT.CPP user registers one
                       node type per pattern and reads its ports. The type is
                       :func:`~rbt_cli.interop.btcpp.export.pattern_id` of the pattern (its literal words
                       in CamelCase; see there for collisions). Of several patterns that fit a label, the
                       one with the most literal text wins, then the first given. A pattern whose
                       placeholder is no BT.CPP port name (``name``, ``ID``, ``_x``) is not typed.
                       An unbound placeholder stays as it is: ``<Pick obj="{box}"/>``, which BT.CPP
                       reads as the blackboard entry ``box``.
                       A label no pattern fits (and every leaf without ``patterns``):
                       ``<Pick_b_box name="pick b_box"/>`` (v4's compact form): ``name`` is the exact
                       label (what Groot2 shows, and what import reads back); the tag is the node ID,
                       the label made a C++-style identifier (runs of other characters become ``_``,
                       first letter upper case, ``_2``... on collisions and on BT.CPP's own node
                       names), one per distinct label, declared as ``<Action>`` or ``<Condition>`` in
                       ``<TreeNodesModel>`` so a BT.CPP user registers one node type per leaf. (BT.CPP
                       4.8 rejects the explicit ``<Condition ID=...>`` form under ReactiveSequence.)
=====================  ==========================================================================

Import (:func:`import_btcpp`) reads ``Sequence``/``ReactiveSequence``/``Fallback``/``ReactiveFallback``/
``Parallel``, ``Inverter``/``RetryUntilSuccessful``/``Timeout``/``ForceSuccess``/``ForceFailure``,
``SubTree``, ``Action``/``Condition`` leaves and leaves declared in ``<TreeNodesModel>``; it strips the
re-tick wrappers directly under a ``Parallel``. A leaf's label is its ``name`` (or its ID); for a type whose
model has an ``rbt_pattern``, it is the pattern with the node's port values put in (a port's ``default``
where the node leaves it out), and ``name`` is only BT.CPP's instance name. It reverses Algorithm 1:
conditions become the pre/postconditions of the child they guard, and the wrappers export wrote (``x goal``,
``x preconditions``, ``goals``) fold back into their parent's ``params``. Anything else is refused with its
line; the result is checked with the LTM validator, and each task is instantiated again and compared with
the XML, before anything is written.

Modules: :mod:`~rbt_cli.interop.btcpp.common` (the BT.CPP names both directions share),
:mod:`~rbt_cli.interop.btcpp.export`, :mod:`~rbt_cli.interop.btcpp.safe_xml` (the hardened parser),
:mod:`~rbt_cli.interop.btcpp.reader` (the subset as ``BNode`` trees) and
:mod:`~rbt_cli.interop.btcpp.importer` (``BNode`` trees back into LTM JSON).
"""

from __future__ import annotations

from rbt_cli.interop.btcpp.common import BTCPP_FORMAT, BUILTIN_NODES, PATTERN_KEY, RETICK_NAME, RETICK_TAG
from rbt_cli.interop.btcpp.export import (
    BtcppExport,
    LeafType,
    export_btcpp,
    leaf_id,
    parallel_counts,
    pattern_id,
)
from rbt_cli.interop.btcpp.importer import BtcppImport, import_btcpp
from rbt_cli.interop.btcpp.reader import CONTROLS, DECORATORS, BKind, BNode
from rbt_cli.interop.btcpp.safe_xml import MAX_XML_DEPTH, XmlElement, parse_xml

__all__ = [
    "BTCPP_FORMAT",
    "BUILTIN_NODES",
    "CONTROLS",
    "DECORATORS",
    "MAX_XML_DEPTH",
    "PATTERN_KEY",
    "RETICK_NAME",
    "RETICK_TAG",
    "BKind",
    "BNode",
    "BtcppExport",
    "BtcppImport",
    "LeafType",
    "XmlElement",
    "export_btcpp",
    "import_btcpp",
    "leaf_id",
    "parallel_counts",
    "parse_xml",
    "pattern_id",
]
