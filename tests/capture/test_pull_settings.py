"""PullSettings: the noise-aware settings validate and round-trip."""

from __future__ import annotations

import pytest

from fauna_nb.capture.pull_settings import PullSettings


def test_noise_settings_round_trip_and_default_off():
    s = PullSettings()
    # bare settings: nothing noise-aware (the behaviour of the settings without them)
    assert (s.noise_weight, s.branch_noise_depth, s.noise_tolerance, s.smooth_passes) == (
        0.0, 0.0, 0.0, 0)
    t = s.replace(noise_weight=60.0, branch_noise_depth=2.0, noise_tolerance=0.01,
                  smooth_passes=2, smooth_weight=20.0, noise_floor=0.05, noise_window=4)
    back = PullSettings.from_state(*t.to_state())
    assert back == t and back.smooth_passes == 2 and back.noise_window == 4
    # a state saved before these settings existed still loads, with them off
    meta = dict(s.to_state()[0])
    for k in ("noise_floor", "noise_window", "noise_weight", "branch_noise_depth",
              "smooth_passes", "smooth_weight", "noise_tolerance"):
        meta.pop(k)
    assert PullSettings.from_state(meta) == s


@pytest.mark.parametrize("name, value", [
    ("noise_weight", -1.0), ("noise_floor", float("nan")), ("branch_noise_depth", -0.1),
    ("smooth_weight", float("inf")), ("noise_tolerance", -1e-3), ("smooth_passes", -1),
    ("noise_window", -2),
])
def test_bad_noise_settings_are_refused(name, value):
    with pytest.raises(ValueError, match=name):
        PullSettings(**{name: value})
