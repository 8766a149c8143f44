"""Layer 1: Ctrl-C / SIGTERM held off until a block that must not stop halfway has finished
(objdis.train.interrupts: the trainer's update and its metrics row)."""

from __future__ import annotations

import os
import signal
import threading

import pytest

from objdis.train.interrupts import deferred_interrupts


def _raise(signum, frame):
    raise KeyboardInterrupt  # what objdis.cli.main installs for SIGTERM


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_an_interrupt_in_the_block_comes_after_it(sig):
    previous = signal.signal(sig, _raise)
    done = []
    try:
        with pytest.raises(KeyboardInterrupt):
            with deferred_interrupts():
                os.kill(os.getpid(), sig)
                done.append("first half")
                done.append("second half")
        assert done == ["first half", "second half"]
        assert signal.getsignal(sig) is _raise  # the caller's handler is back
        with pytest.raises(KeyboardInterrupt):  # and acts at once outside the block
            os.kill(os.getpid(), sig)
            for _ in range(10_000_000):
                pass
    finally:
        signal.signal(sig, previous)


def test_no_interrupt_no_raise_and_errors_pass_through():
    before = signal.getsignal(signal.SIGINT)
    with deferred_interrupts():
        pass
    with pytest.raises(ValueError):
        with deferred_interrupts():
            raise ValueError("the block's own error")
    assert signal.getsignal(signal.SIGINT) is before


def test_outside_the_main_thread_it_does_nothing():
    seen = []
    t = threading.Thread(target=lambda: seen.append(_run_in_thread()))
    t.start()
    t.join()
    assert seen == ["ran"]


def _run_in_thread() -> str:
    with deferred_interrupts():  # (signal.signal would raise ValueError here)
        return "ran"
