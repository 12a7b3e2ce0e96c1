"""The agreement benchmark's switch of the reach and room checks is the running context's, not the
process's: a thread (or a context) of its own keeps the checks on; leaving the block restores them."""

from __future__ import annotations

import contextvars
import threading

import pytest

from rbt_cli.tabletop import reach, unchecked

FAR = (0.95, 0.0, 0.025)


def test_off_is_the_contexts_own() -> None:
    seen: list[unchecked.Checks] = []
    with unchecked.off(reach=True, room=True):
        assert unchecked.current() == unchecked.Checks(reach=False, room=False) == unchecked.CHECKS
        assert reach.reach_problem(FAR) is None
        worker = threading.Thread(target=lambda: seen.append(unchecked.current()))
        worker.start()
        worker.join()
        elsewhere = contextvars.Context().run(unchecked.current)
        assert elsewhere == unchecked.Checks()
    assert seen == [unchecked.Checks()]  # the other thread's checks stayed on
    assert unchecked.current() == unchecked.Checks() and reach.reach_problem(FAR) is not None


def test_nested_blocks_restore_what_was_before() -> None:
    with unchecked.off(room=True):
        with unchecked.off(reach=True):
            assert unchecked.current() == unchecked.Checks(reach=False, room=False)
        assert unchecked.current() == unchecked.Checks(reach=True, room=False)
        with pytest.raises(RuntimeError), unchecked.off(reach=True):
            raise RuntimeError
        assert unchecked.current() == unchecked.Checks(reach=True, room=False)
    assert unchecked.current() == unchecked.Checks()
    with pytest.raises(AttributeError):
        unchecked.CHEKS  # noqa: B018 -- only CHECKS is read through the module
