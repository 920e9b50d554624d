"""The playback thread, headless."""

import threading
import time

import pytest

from fauna_nb.widgets.player import Player


def _wait(pred, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not pred() and time.monotonic() < deadline:
        time.sleep(0.005)
    return pred()


def test_plays_in_order_prepares_ahead_and_stops_at_the_end():
    shown, prepared, stopped = [], [], []
    p = Player(6, 500.0, shown.append, on_stop=stopped.append, prepare=prepared.append)
    p.play(1)
    assert _wait(lambda: stopped)
    assert shown == [2, 3, 4, 5] and prepared == [2, 3, 4, 5] and stopped == [5]
    assert p.shown == 4 and not p.playing


def test_pause_stops_before_the_next_frame():
    shown = []
    p = Player(10_000, 200.0, shown.append)
    p.play(0)
    assert _wait(lambda: len(shown) >= 5)
    last = p.pause()
    n = len(shown)
    time.sleep(0.05)
    assert len(shown) == n and shown[-1] == last and not p.playing


def test_loop_wraps_to_frame_zero():
    shown = []
    p = Player(3, 500.0, shown.append, loop=True)
    p.play(1)
    assert _wait(lambda: len(shown) >= 5)
    p.pause()
    assert shown[:5] == [2, 0, 1, 2, 0]


def test_waits_while_the_page_lags():
    shown = []
    acked = [0]
    gate = threading.Event()

    def lag():
        return len(shown) - acked[0]

    p = Player(100, 1000.0, shown.append, lag=lag, max_in_flight=2, stall_s=5.0)
    p.play(0)
    assert _wait(lambda: len(shown) == 3)
    time.sleep(0.05)
    assert len(shown) == 3  # 3 unacknowledged frames > 2: waiting
    acked[0] = 3
    assert _wait(lambda: len(shown) == 6)
    gate.set()
    p.pause()


def test_bad_arguments():
    with pytest.raises(ValueError, match="fps"):
        Player(10, 0.0, print)
    with pytest.raises(ValueError, match="n_frames"):
        Player(0, 24.0, print)
