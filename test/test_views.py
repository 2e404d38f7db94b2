# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The views: the scene (stewart_sim.scene), the GIF of a recorded run (stewart bag animate)."""

import numpy as np
import pytest

from stewart_platform.app.bag import BagError
from stewart_platform.app.bag.animate import animate, frame_times
from stewart_platform.kinematics import leg_lengths, rotation_matrix
from stewart_platform.preset import load_preset
from stewart_sim.scene import leg_colours, scene

pytestmark = pytest.mark.model

PLATFORM = load_preset()
GEO = PLATFORM.geometry
HOME = np.array(GEO.home_pose)


def test_scene_joints_and_legs_follow_the_pose():
    pose = HOME + np.array([0.03, -0.02, 0.05, 0.02, -0.01, 0.04])
    sc = scene(PLATFORM, pose)
    rot = rotation_matrix(pose[3:])
    np.testing.assert_allclose(sc.platform_joints, pose[:3] + GEO.p_p_i @ rot.T, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(sc.platform_joints - sc.base_joints, axis=1),
                               leg_lengths(GEO, pose), atol=1e-12)
    # barrel of the retracted length from the base joint, rod of the stroke from the platform
    np.testing.assert_allclose(np.linalg.norm(sc.barrel_end - sc.base_joints, axis=1), GEO.l_min)
    np.testing.assert_allclose(np.linalg.norm(sc.rod_end - sc.platform_joints, axis=1),
                               GEO.l_max - GEO.l_min)
    # the rod points back along the leg axis: its end lies on the segment base -> platform
    along = np.einsum('ij,ij->i', sc.rod_end - sc.base_joints, sc.directions)
    assert np.all((along > 0) & (along < sc.lengths))


def test_stroke_and_pressure_colours():
    y = np.zeros((6, 3))
    y[:, 0] = [GEO.l_min, GEO.l_max, 0.5 * (GEO.l_min + GEO.l_max), np.nan, GEO.l_min, GEO.l_max]
    act = PLATFORM.actuator
    y[:, 2] = [act.tank_pressure, act.supply_pressure, 0.5 * act.supply_pressure, np.nan, 0, 0]
    sc = scene(PLATFORM, HOME, y)
    assert sc.stroke_use[0] == 0.0 and sc.stroke_use[1] == 1.0 and sc.stroke_use[2] == 0.5
    assert sc.lengths[3] == pytest.approx(leg_lengths(GEO, HOME)[3])   # NaN: the IK length
    rgb = leg_colours(sc, PLATFORM, 'stroke')
    assert rgb[0, 0] > 0.8 and rgb[0, 1] < 0.2            # at a stop: red
    assert rgb[2, 1] > 0.7 and rgb[2, 0] < 0.2            # mid-stroke: green
    p = leg_colours(sc, PLATFORM, 'pressure')
    assert p[0, 2] > 0.9 and p[1, 0] > 0.85 and np.allclose(p[3], 0.5)
    with pytest.raises(ValueError, match='colour mode'):
        leg_colours(sc, PLATFORM, 'rainbow')


def test_frame_times_cap_and_speed_up():
    t = np.arange(5001) * 1e-3                                  # 5 s at 1 kHz
    idx, speed = frame_times(t, fps=10, max_frames=150)
    assert len(idx) == 51 and speed == 1.0 and idx[0] == 0 and idx[-1] == 5000
    t = np.arange(600001) * 1e-3                                # 10 minutes
    idx, speed = frame_times(t, fps=10, max_frames=150)
    assert len(idx) == 150 and speed == pytest.approx(600 * 10 / 149)
    with pytest.raises(BagError):
        frame_times([])


@pytest.fixture(scope='module')
def run_bag(tmp_path_factory):
    from stewart_control.laws import make_law
    from stewart_control.trajectories import sine
    from stewart_platform.app.bag import synthetic as syn
    from stewart_sim.closed_loop import run_closed_loop
    from stewart_sim.plant import Plant
    t = np.arange(1000) * 1e-3
    traj = sine(t, 'x', 0.05, 1.0, HOME)
    res = run_closed_loop(Plant(PLATFORM), make_law('pressure_feedback', PLATFORM),
                          leg_lengths(GEO, traj.poses), record_states=True)
    path = tmp_path_factory.mktemp('anim') / 'bag'
    syn.closed_loop_bag(path, PLATFORM, res, poses6=traj.poses)
    return path


def test_animate_writes_a_gif_of_the_run(run_bag, tmp_path):
    from PIL import Image
    out = tmp_path / 'run.gif'
    s = animate(run_bag, out, PLATFORM, fps=5)
    assert s['frames'] == 6 and s['pose_source'] == 'platform_pose'
    with Image.open(out) as im:
        assert im.format == 'GIF' and im.n_frames == 6 and im.size[0] >= 600
        im.seek(3)
        frame = np.asarray(im.convert('RGB'))
    assert frame.std() > 10                          # a drawing, not a blank frame


def test_animate_refuses_what_it_did_not_write(run_bag, tmp_path):
    import argparse

    from stewart_platform.app.bag import animate as mod
    parser = argparse.ArgumentParser()
    mod.configure_parser(parser)
    keep = tmp_path / 'notes.txt'
    keep.write_text('mine')
    with pytest.raises(BagError, match='gif'):
        mod.command(parser.parse_args([str(run_bag), '--out', str(keep)]), PLATFORM)
    gif = tmp_path / 'old.gif'
    gif.write_bytes(b'GIF89a')
    with pytest.raises(BagError, match='--force'):
        mod.command(parser.parse_args([str(run_bag), '--out', str(gif)]), PLATFORM)
    assert keep.read_text() == 'mine'


def test_warmup_compiles_what_the_nodes_use():
    """After warm_up, a fresh process loads every kernel it calls from numba's cache: no
    dispatcher misses the cache (a miss is a compilation).
    """
    import subprocess
    import sys
    code = ('import json, numba; from stewart_platform.preset import load_preset; '
            'from stewart_platform.app.warmup import warm_up; warm_up(load_preset()); '
            'from stewart_platform import hydraulics, kernels; from stewart_sim import plant; '
            'd = [getattr(m, n) for m in (kernels, hydraulics, plant) for n in dir(m)]; '
            'd = [f for f in d if isinstance(f, numba.core.registry.CPUDispatcher)]; '
            'print(json.dumps({f.__name__: [sum(f.stats.cache_hits.values()), '
            'sum(f.stats.cache_misses.values())] for f in d}))')
    subprocess.run([sys.executable, '-c', code], check=True, capture_output=True, timeout=900)
    out = subprocess.run([sys.executable, '-c', code], check=True, capture_output=True,
                         text=True, timeout=900)
    import json
    stats = json.loads(out.stdout.strip().splitlines()[-1])
    used = {name: hm for name, hm in stats.items() if sum(hm)}
    # the plant's integrator, the kinematics and the dynamics, each from the cache
    assert {'period_step', 'outputs_kernel', 'lengths_batch', 'fk_checked', 'jacobian_batch',
            'inverse_dynamics_batch'} <= set(used)
    assert all(misses == 0 for _, misses in used.values()), used
