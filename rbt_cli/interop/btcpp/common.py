"""Names of BehaviorTree.CPP v4 that both the export and the import rely on."""

from __future__ import annotations

BTCPP_FORMAT = "4"
RETICK_TAG = "KeepRunningUntilFailure"
RETICK_NAME = "re-tick"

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
