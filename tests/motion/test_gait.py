"""Gait events, strides, limb phase and classification on synthetic gaits with known truth."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from synthetic_gaits import make_biped_walk, make_gait

from fauna_nb.motion import gait as fg

GAITS = ["walk", "trot", "canter", "gallop"]


def _timing_errors(sg, events):
    """Detected minus true event frames, per (limb, kind); counts must match."""
    errs = {}
    for limb in sg.hooves:
        for kind, truth in (("on", sg.on_times), ("off", sg.off_times)):
            det = np.sort(events[(events.limb == limb) & (events.event == kind)].frame.to_numpy())
            tru = np.sort(truth[limb]) * sg.fs
            assert len(det) == len(tru), (limb, kind, det, tru)
            errs[(limb, kind)] = det - tru
    return errs


@pytest.mark.parametrize("gait", GAITS)
@pytest.mark.parametrize("noise", [0.0, 0.001])
def test_events_within_one_frame(gait, noise):
    sg = make_gait(gait, noise=noise, seed=7)
    ev = fg.detect_hoof_events(sg.to_dataframe())
    errs = np.concatenate(list(_timing_errors(sg, ev).values()))
    assert len(errs) >= 28
    assert np.abs(errs).max() < 1.0
    if noise == 0:
        assert np.abs(errs).max() < 0.25  # sub-frame timing, not just the nearest frame


@pytest.mark.parametrize("gait", GAITS)
def test_stride_table_duty_factor_and_length(gait):
    sg = make_gait(gait, noise=0.001, seed=3)
    st = fg.compute_stride_table(fg.detect_hoof_events(sg.to_dataframe()))
    assert list(st.index.names) == ["limb", "stride"]
    assert set(st.index.get_level_values("limb")) == {"LF", "RF", "LH", "RH"}
    assert np.abs(st["duty_factor"] - sg.duty_factor).max() < 0.02
    assert np.abs(st["duration"] - sg.stride_s).max() < 1.0 / sg.fs
    assert np.abs(st["frequency"] - 1 / sg.stride_s).max() < 0.05
    assert np.abs(st["stride_length"] - sg.stride_length).max() < 0.01
    np.testing.assert_allclose(st["stance"] + st["swing"], st["duration"])


@pytest.mark.parametrize("gait", GAITS)
def test_limb_phase_within_002(gait):
    sg = make_gait(gait, noise=0.001, seed=11)
    ph = fg.compute_limb_phases(fg.detect_hoof_events(sg.to_dataframe()))
    assert len(ph) >= 3
    for side in "LR":
        lp = ph[f"limb_phase_{side}"].to_numpy()
        assert np.isfinite(lp).sum() >= 3  # only a stride cut by the clip's end may lack it
        assert np.nanmax(np.abs(lp - sg.limb_phase(side))) < 0.02


@pytest.mark.parametrize("gait", GAITS + ["pace"])
def test_classification(gait):
    sg = make_gait(gait, noise=0.001, seed=5)
    cl = fg.classify_gait(fg.detect_hoof_events(sg.to_dataframe()))
    assert (cl["gait"] == gait).all(), cl[["gait", "limb_phase", "hind_pair_phase",
                                           "fore_pair_phase", "duty_factor"]]
    if gait in ("canter", "gallop"):
        assert (cl["lead"] == "L").all() and not cl["symmetrical"].any()
    else:
        assert cl["symmetrical"].all()


def test_footfall_sequences():
    walk = fg.compute_limb_phases(fg.detect_hoof_events(make_gait("walk").to_dataframe()))
    assert set(fg.compute_footfall_sequence(walk)) == {"LH LF RH RF"}
    trot = fg.compute_limb_phases(fg.detect_hoof_events(make_gait("trot").to_dataframe()))
    assert set(fg.compute_footfall_sequence(trot)) == {"LH+RF RH+LF"}
    gallop = fg.compute_limb_phases(fg.detect_hoof_events(make_gait("gallop").to_dataframe()),
                                 reference="RH")
    assert set(fg.compute_footfall_sequence(gallop)) == {"RH LH RF LF"}


def test_events_from_mapping_and_validation():
    sg = make_gait("walk")
    ev = fg.detect_hoof_events(sg.hooves, sg.fs)
    assert list(ev.columns) == ["limb", "event", "frame", "time", "x", "y", "z"]
    assert (np.diff(ev["time"]) >= 0).all()
    on = ev[ev.event == "on"]
    np.testing.assert_allclose(on["y"], 0.0, atol=1e-12)  # stance position on the ground
    with pytest.raises(ValueError, match="fs"):
        fg.detect_hoof_events(sg.hooves)
    with pytest.raises(KeyError, match="LF"):
        fg.detect_hoof_events(pd.DataFrame({("x", "position", "x"): [0.0]}), 60)
    with pytest.raises(ValueError, match="speed_threshold"):
        fg.detect_hoof_events(sg.hooves, 60, speed_threshold=-1)
    with pytest.raises(ValueError, match="shape"):
        fg.detect_hoof_events({"LF": np.zeros((5, 2))}, 60)


def test_zeni_on_synthetic_walk():
    """Heel strike is the maximum of heel-minus-pelvis; in this synthetic walk that is the
    true footfall. Toe-off by Zeni lags the true lift-off (the toe starts from rest); it must
    match the analytic extremum of toe-minus-pelvis within a frame."""
    sg = make_biped_walk()
    swing = (1 - sg.duty_factor) * sg.stride_s
    r = swing / sg.stride_s
    s_star = (4 - np.sqrt(16 - 12 * r)) / 6  # where toe speed reaches the pelvis speed
    for side in "LR":
        ev = fg.detect_zeni_events(sg.hooves[f"{side}_heel"], sg.hooves[f"{side}_toe"], sg.pelvis,
                                sg.fs, limb=side)
        hs = ev[ev.event == "on"].frame.to_numpy()
        to = ev[ev.event == "off"].frame.to_numpy()
        true_hs = sg.on_times[side] * sg.fs
        assert len(hs) == len(true_hs) and np.abs(hs - true_hs).max() < 1.0
        zeni_to = (sg.off_times[side] + s_star * swing) * sg.fs
        zeni_to = zeni_to[zeni_to < len(sg.pelvis) - 2]
        assert len(to) == len(zeni_to) and np.abs(to - zeni_to).max() < 1.0
    st = fg.compute_stride_table(ev)
    assert np.abs(st["duration"] - sg.stride_s).max() < 1 / sg.fs


def _cmu_clip():
    from fauna_nb.data import cmu_walk_path
    from fauna_nb.io import bvh
    from fauna_nb.model import joint_positions

    sk, motion = bvh.read_bvh(cmu_walk_path(), scale=bvh.CMU_SCALE)
    jp = joint_positions(sk, motion)
    return sk, motion, jp


def test_contacts_on_cmu_clip_are_consistent():
    """CMU subject 01 trial 01 (120 Hz) is a sequence of two-footed forward jumps, not a
    walk, so it has no stride truth. What must hold on this real capture: inside every
    detected stance the toe joint is near the floor and nearly still, and whenever it is
    well above the floor no stance is reported."""
    sk, motion, jp = _cmu_clip()
    names = sk.names
    for side in ("Left", "Right"):
        toe = jp[:, names.index(f"{side}ToeBase")]
        ev = fg.detect_hoof_events({side: toe}, motion.fps, contact_tolerance=0.01,
                                lift_distance=0.02, lift_height=0.02)
        on = ev[ev.event == "on"].frame.to_numpy()
        off = ev[ev.event == "off"].frame.to_numpy()
        assert len(on) >= 8 and len(off) >= 8
        in_stance = np.zeros(len(toe), bool)
        for a in on:
            later = off[off > a]
            if later.size:
                in_stance[int(np.ceil(a)):int(np.floor(later[0])) + 1] = True
        floor = np.percentile(toe[:, 1], 2)
        speed = np.linalg.norm(np.gradient(toe, 1 / motion.fps, axis=0), axis=1)
        assert (toe[in_stance, 1] < floor + 0.05).all()
        assert np.median(speed[in_stance]) < 0.1  # mocap toe joints slide a little
        assert not in_stance[toe[:, 1] > floor + 0.10].any()


def test_normalize_cycles_and_range_of_motion():
    fs, T = 100.0, 0.8
    n = 400
    t = np.arange(n) / fs
    x = 20 * np.sin(2 * np.pi * (t - 0.13) / T) + 5
    df = pd.DataFrame({("LF_fetlock", "angle", "flexion"): x},
                      index=pd.Index(np.arange(n), name="frame"))
    df.columns = pd.MultiIndex.from_tuples(df.columns, names=["segment", "quantity", "component"])
    on = (0.13 + T * np.arange(5)) * fs  # sub-frame cycle starts
    cyc = fg.normalize_cycles(df, on)
    assert list(cyc.index.names) == ["stride", "percent"]
    assert cyc.index.get_level_values("stride").unique().tolist() == [0, 1, 2, 3]
    pct = np.linspace(0, 100, 101)
    expect = 20 * np.sin(2 * np.pi * pct / 100) + 5
    for k in range(4):
        got = cyc.xs(k, level="stride")[("LF_fetlock", "angle", "flexion")].to_numpy()
        assert np.abs(got - expect).max() < 0.05
    cubic = fg.normalize_cycles(df, on, method="cubic")
    assert np.abs(cubic.xs(1, level="stride").iloc[:, 0].to_numpy() - expect).max() < 1e-3
    rom = fg.compute_range_of_motion(cyc)
    assert list(rom.index.names) == ["segment", "quantity", "component", "stride"]
    assert np.abs(rom["range"] - 40).max() < 0.05
    assert (rom["percent_at_max"] == 25).all() and (rom["percent_at_min"] == 75).all()
    with pytest.raises(ValueError, match="two cycle"):
        fg.normalize_cycles(df, [3.0])


def test_stride_table_is_never_silently_empty():
    from fauna_nb.motion.gait import StrideWarning

    empty = pd.DataFrame({"limb": [], "event": [], "frame": [], "time": []})
    empty.attrs["fps"] = 30.0
    with pytest.warns(StrideWarning, match="no hoof events"):
        assert len(fg.compute_stride_table(empty)) == 0
    one = pd.DataFrame({"limb": ["LF", "LF", "RH", "RH", "RH"],
                        "event": ["on", "off", "on", "off", "on"],
                        "frame": [2.0, 8.0, 1.0, 6.0, 21.0], "time": [0.0] * 5})
    one.attrs["fps"] = 30.0
    with pytest.warns(StrideWarning, match=r"\['LF'\]"):
        st = fg.compute_stride_table(one)
    assert list(st.index.get_level_values("limb")) == ["RH"]
