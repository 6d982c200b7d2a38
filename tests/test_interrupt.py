"""swaqjax.interrupt: what the first and the second Ctrl-C do, and the worker-thread wait.

The end-to-end paths (a real SIGINT to a training subprocess) are in tests/test_train.py.
"""

from __future__ import annotations

import signal
import threading
import time

import pytest

from swaqjax.interrupt import EXIT_INTERRUPTED, Interrupts


class Exited(Exception):
    pass


def _interrupts(lines, closed=None):
    def fake_exit(code):
        raise Exited(code)

    closed = [] if closed is None else closed
    return Interrupts(lines.append, kept=lambda: "the checkpoint of iteration 7 is kept; continue with: X",
                      before_exit=lambda: closed.append("closed"), exit=fake_exit)


def test_first_ctrl_c_while_training_asks_to_stop_and_second_exits_at_once(capfd):
    lines, closed = [], []
    stop = _interrupts(lines, closed)
    stop.pending = True  # iterations run since the last checkpoint
    stop(signal.SIGINT, None)
    assert stop.requested and lines == []  # the line is printed by the main thread, not the handler
    stop.announce()
    assert len(lines) == 1 and "stopping after the running iteration" in lines[0] and "again" in lines[0]
    with pytest.raises(Exited) as e:
        stop(signal.SIGINT, None)
    assert e.value.args == (EXIT_INTERRUPTED,) and closed == ["closed"]
    err = capfd.readouterr().err
    assert "aborted: the checkpoint of iteration 7 is kept; continue with: X" in err


def test_ctrl_c_with_nothing_to_save_exits_at_once(capfd):
    lines = []
    stop = _interrupts(lines)
    assert not stop.pending  # building, restoring or compiling the first chunk
    with pytest.raises(Exited):
        stop(signal.SIGINT, None)
    assert not stop.requested and "aborted:" in capfd.readouterr().err


@pytest.fixture
def sigint_default():
    """SIGINT at Python's default handler for the test (a shell's background job inherits it
    ignored, and `Interrupts` then rightly installs nothing), restored afterwards."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_an_ignored_sigint_stays_ignored(sigint_default):
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # nohup, or a background job of a shell
    with _interrupts([]) as stop:
        assert not stop.installed and signal.getsignal(signal.SIGINT) is signal.SIG_IGN


def test_run_in_worker_keeps_the_main_thread_free_for_the_signal(sigint_default):
    lines = []
    stop = _interrupts(lines)
    with stop:
        assert stop.installed and signal.getsignal(signal.SIGINT) is stop
        stop.pending = True
        seen = {}

        def slow():
            seen["thread"] = threading.current_thread().name
            time.sleep(0.5)
            return 42

        # a SIGINT raised while the worker runs is handled by the main thread before the worker ends
        timer = threading.Timer(0.1, lambda: signal.raise_signal(signal.SIGINT))
        timer.start()
        t0 = time.monotonic()
        assert stop.run(slow) == 42
        timer.join()
        assert stop.requested and seen["thread"] != threading.main_thread().name
        assert any("stopping after the running iteration" in s for s in lines)
        assert time.monotonic() - t0 >= 0.5  # the running work itself is not cut short
        with pytest.raises(ZeroDivisionError):  # the worker's exception comes back to the caller
            stop.run(lambda: 1 / 0)
    assert not stop.installed and signal.getsignal(signal.SIGINT) is not stop
