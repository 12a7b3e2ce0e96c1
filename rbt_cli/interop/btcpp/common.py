"""Names of BehaviorTree.CPP v4 that both the export and the import rely on."""

from __future__ import annotations

BTCPP_FORMAT = "4"
RETICK_TAG = "KeepRunningUntilFailure"
RETICK_NAME = "re-tick"
#: The key of the ``<Metadata>`` field that holds a node type's label pattern in ``<TreeNodesModel>``.
PATTERN_KEY = "rbt_pattern"
#: The C++ type written for every input port: a placeholder's value is text.
PORT_TYPE = "std::string"
#: Model children that may hold text (BT.CPP writes a port's description as its text).
MODEL_TEXT = frozenset(["input_port", "output_port", "inout_port", "description"])


def is_port_name(name: str) -> bool:
    """Whether BT.CPP 4 takes ``name`` as a port: an ASCII letter first, and not ``name`` or ``ID``.

    (BT.CPP reserves names starting with ``_`` for its pre/post conditions.)
    """
    return bool(name) and name.isascii() and name[0].isalpha() and name not in ("name", "ID")


#: Node IDs BehaviorTree.CPP 4.x registers itself, and its XML's own tags: no leaf ID may be one of them.
BUILTIN_NODES = frozenset(
    [
        "AlwaysSuccess",
        "AlwaysFailure",
        "Script",
        "ScriptCondition",
        "SetBlackboard",
        "UnsetBlackboard",
        "Sleep",
        "WasEntryUpdated",
        "SubTree",
        "Sequence",
        "SequenceWithMemory",
        "ReactiveSequence",
        "Fallback",
        "ReactiveFallback",
        "Parallel",
        "ParallelAll",
        "IfThenElse",
        "WhileDoElse",
        "Switch2",
        "Switch3",
        "Switch4",
        "Switch5",
        "Switch6",
        "ManualSelector",
        "TryCatch",
        "Inverter",
        "RetryUntilSuccessful",
        "KeepRunningUntilFailure",
        "Repeat",
        "Timeout",
        "Delay",
        "ForceSuccess",
        "ForceFailure",
        "RunOnce",
        "Precondition",
        "SkipUnlessUpdated",
        "WaitValueUpdate",
        "LoopInt",
        "LoopBool",
        "LoopDouble",
        "LoopString",
        "EntryUpdatedAction",
        "EntryUpdatedDecorator",
        "Action",
        "Condition",
        "Control",
        "Decorator",
        "root",
        "BehaviorTree",
        "TreeNodesModel",
        "include",
    ]
)
