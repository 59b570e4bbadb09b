import numpy as np
import pytest

pytest.importorskip("trimesh")

from _simworld import BoxScene, box_map, mesh_distance, room_with_pillar, to_world, wavy_run  # noqa: E402

from topoeval.errors import TopoevalError  # noqa: E402
from topoeval.sim import open_episode, simulate  # noqa: E402
from topoeval.trajectory import write_tum  # noqa: E402


@pytest.fixture(scope="module")
def scene():
    return BoxScene("pillar-room", room_with_pillar(floor_z=0.2), floor_z=0.2, meta={"kind": "test"})


def _sim(scene, path, **kw):
    kw.setdefault("trajectory", wavy_run(30))
    kw.setdefault("gt_map", box_map())
    return simulate(scene, out=path, **kw)


def test_simulated_episode_is_complete(scene, tmp_path):
    calls = []
    path = _sim(scene, tmp_path / "a.episode", progress=lambda d, n: calls.append((d, n)))
    ep = open_episode(path)
    traj = wavy_run(30)
    assert len(ep) == 30 and calls[-1] == (30, 30)
    assert ep.meta["source"] == "simulated" and ep.meta["scene"]["name"] == "pillar-room"
    assert ep.meta["sensor"]["name"] == "panoramic" and ep.meta["sensor"]["options"]["width"] == 64
    assert ep.meta["noise"]["name"] == "paper" and ep.meta["noise"]["options"]["sigma_w"] == 0.015
    assert ep.meta["raycast_backend"] == "embreex" and ep.meta["seed"] == 0
    np.testing.assert_allclose(ep.gt_trajectory().planar(), traj.planar(), atol=1e-12)
    np.testing.assert_allclose(ep.odom_poses[0], ep.gt_poses[0], atol=1e-12)
    assert not np.allclose(ep.odom_poses[-1, :2], ep.gt_poses[-1, :2], atol=1e-6)
    for f in ep.frames(0, 30, ):
        if f.index % 10:
            continue
        x, y, yaw = f.gt_xy_yaw
        d = mesh_distance(scene.mesh, to_world(f.points, x, y, yaw, floor_z=0.2))
        assert d.max() < 2e-3  # stored to the millimetre


def test_same_seed_same_bytes(scene, tmp_path):
    kw = dict(sensor="lidar", sensor_options={"range_noise_std": 0.01})
    a = _sim(scene, tmp_path / "a.episode", seed=4, **kw)
    b = _sim(scene, tmp_path / "b.episode", seed=4, **kw)
    c = _sim(scene, tmp_path / "c.episode", seed=5, **kw)
    assert a.read_bytes() == b.read_bytes()
    ea, ec = open_episode(a), open_episode(c)
    assert not np.array_equal(ea.odom_poses, ec.odom_poses)
    np.testing.assert_array_equal(ea.gt_poses, ec.gt_poses)
    assert not np.array_equal(next(ea.frames()).scan, next(ec.frames()).scan)


def test_no_noise_gives_ground_truth_odometry(scene, tmp_path):
    ep = open_episode(_sim(scene, tmp_path / "a.episode", noise="none", sensor="lidar"))
    np.testing.assert_allclose(ep.odom_poses, ep.gt_poses, atol=1e-9)
    f = next(ep.frames())
    assert f.scan.shape == (360,) and ep.scan_spec["beams"] == 360
    assert ep.meta["sensor"]["scan"]["range_max"] == 12.0


def test_max_length_cuts_the_run(scene, tmp_path):
    traj = wavy_run(90)
    ep = open_episode(_sim(scene, tmp_path / "a.episode", trajectory=traj, max_length_m=2.0, sensor="lidar"))
    assert 1 < len(ep) < 90
    assert ep.gt_trajectory().path_length() <= 2.0


def test_bad_sensor_or_noise(scene, tmp_path):
    with pytest.raises(TopoevalError, match="unknown sensor"):
        _sim(scene, tmp_path / "a.episode", sensor="sonar")
    with pytest.raises(TopoevalError, match="noise model 'paper' has no option"):
        _sim(scene, tmp_path / "a.episode", noise_options={"sigma": 1})
    assert not (tmp_path / "a.episode").exists()


def _suite():
    scenes = pytest.importorskip("topoeval.scenes")
    try:
        return scenes, scenes.list_scenes()
    except Exception as err:  # the scene suite may not be built in this checkout
        pytest.skip(f"scene suite unavailable: {err}")


def test_suite_scene_end_to_end(tmp_path):
    scenes, names = _suite()
    scene = scenes.get_scene(names[0])
    path = simulate(scene, out=tmp_path / "s.episode", max_length_m=3.0, sensor="lidar")
    ep = open_episode(path)
    assert len(ep) > 1 and ep.meta["scene"]["name"] == names[0]
    assert ep.gt_map.shape[0] > 0


def test_cli_simulate_and_info(tmp_path, capsys):
    from topoeval.cli import main

    scenes, names = _suite()
    traj = scenes.scene_trajectory(scenes.get_scene(names[0]), seed=0, max_length_m=2.0)
    write_tum(traj, tmp_path / "gt.tum")
    out = tmp_path / "c.episode"
    rc = main(["simulate", "--scene", names[0], "--out", str(out), "--trajectory", str(tmp_path / "gt.tum"),
               "--sensor", "lidar", "-S", "beams=90", "--noise", "white", "-q"])
    assert rc == 0 and out.exists()
    assert open_episode(out).scan_spec["beams"] == 90
    assert main(["episode", "info", str(out)]) == 0
    assert "frames" in capsys.readouterr().out


def test_cli_errors_are_one_line(tmp_path, capsys):
    from topoeval.cli import main

    rc = main(["simulate", "--scene", "x", "--out", str(tmp_path / "e.episode"), "--sensor", "sonar"])
    assert rc == 1
    assert "error: unknown sensor 'sonar'" in capsys.readouterr().err
    rc = main(["simulate", "--scene", "x", "--out", str(tmp_path / "e.episode"), "-N", "sigma"])
    assert rc == 1
    assert "KEY=VALUE" in capsys.readouterr().err
    (tmp_path / "bad.episode").write_text("nope")
    assert main(["episode", "info", str(tmp_path / "bad.episode")]) == 1
    assert "bad.episode: not a topoeval episode" in capsys.readouterr().err
