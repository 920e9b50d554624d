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


def test_unpaced_player_sends_ahead_flushes_and_lets_the_page_finish():
    shown, flushed = [], []
    acked = [0]
    stopped = []
    p = Player(30, 1.0, shown.append, lag=lambda: len(shown) - acked[0], max_in_flight=4,
               stall_s=5.0, pace=False, flush=lambda: flushed.append(len(shown)),
               on_stop=stopped.append)
    p.play(0)
    # at 1 frame/s a paced player would need 5 s: this one fills the window at once
    assert _wait(lambda: len(shown) == 5, timeout=1.0)
    time.sleep(0.05)
    assert len(shown) == 5 and flushed and flushed[-1] == 5  # flushed, then waits for the page
    acked[0] = 29
    assert _wait(lambda: len(shown) == 29, timeout=2.0)
    # the clip's end: flushed, then the player waits for the page to show what it holds
    time.sleep(0.1)
    assert not stopped and p.playing
    acked[0] = 29 + 5
    assert _wait(lambda: stopped, timeout=3.0) and stopped == [29]
