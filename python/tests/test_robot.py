"""The arm as URDF and MJCF, held to two independent rigid-body engines: Pinocchio's RNEA and
MuJoCo's inverse dynamics on the loaded files give gnomon's Q1, Q2, Q3 from gnomon's own q,
q_d, q_dd, and their forward kinematics gnomon's tip P, on random sets under every time law,
with a payload and a non-default arm."""

import numpy as np
import pytest

import gnomon

pin = pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")

ARMS = [
    None,
    {"l1": 0.3, "l2": 0.8, "l3": 0.5, "gravity": 9.7, "payload": 0.4,
     "guide": {"mass": 1.7, "ixx": 0.05, "iyy": 0.07, "izz": 0.03},
     "slider": {"mass": 0.6, "radius": 0.03}, "column": {"izz": 0.01}},
]
LIMITS = {"velocity": [2.0, 3.0, 2.0], "acceleration": [6.0, 10.0, 8.0], "force": [20.0, 30.0, 60.0]}


def random_sets(rng, n, reach):
    steps = rng.uniform(0.3, 1.0, (n, 6))
    theta = np.cumsum(np.column_stack([rng.uniform(0, 1, n), steps]), 1)
    return theta, rng.uniform(0.2, 1.3, (n, 7)), rng.uniform(reach[0] + 0.02, reach[1] - 0.02, (n, 7))


def samples_under(law, arm, rng):
    arm_obj = dict(arm or {})
    reach = (arm_obj.get("l3", 0.65), arm_obj.get("l2", 0.65) + arm_obj.get("l3", 0.65))
    theta, phi, l = random_sets(rng, 3, reach)
    kwargs = {}
    if law == "via-times":
        kwargs["times"] = [np.cumsum(np.r_[0, rng.uniform(0.5, 1.5, 6)]) for _ in range(3)]
        time = {"law": "via-times"}
    elif law == "rest-to-rest":
        time = {"law": "rest-to-rest", "duration": 6.0}
    elif law == "time-optimal":
        arm_obj["limits"] = LIMITS
        time = {"law": "time-optimal", "grid": 200}
    else:
        time = {"law": "constant-rate", "omega": 0.8}
    plan = gnomon.Plan(theta, phi, l, time=time, arm=arm_obj or None, **kwargs)
    ev = gnomon.Evaluator("cpu", arm=arm_obj or None)
    return ev.samples(plan, 300)


@pytest.mark.parametrize("arm", ARMS, ids=["default", "payload"])
@pytest.mark.parametrize("law", ["constant-rate", "rest-to-rest", "via-times", "time-optimal"])
def test_pinocchio_and_mujoco_give_gnomons_forces_and_tip(arm, law):
    rng = np.random.default_rng(3)
    s = samples_under(law, arm, rng)
    model = pin.buildModelFromXML(gnomon.arm_urdf(arm))
    data = model.createData()
    g = (arm or {}).get("gravity", 9.81)
    model.gravity.linear = np.array([0.0, 0.0, -g])
    mj = mujoco.MjModel.from_xml_string(gnomon.arm_mjcf(arm))
    md = mujoco.MjData(mj)
    tip = model.getFrameId("tip", pin.FrameType.BODY)
    for k in range(s["t"].shape[0]):
        q = np.column_stack([s["theta"][k], s["phi"][k], s["l"][k]])
        qd = np.column_stack([s["theta_d"][k], s["phi_d"][k], s["l_d"][k]])
        qdd = np.column_stack([s["theta_dd"][k], s["phi_dd"][k], s["l_dd"][k]])
        Q = np.column_stack([s["q1"][k], s["q2"][k], s["q3"][k]])
        P = np.column_stack([s["x"][k], s["y"][k], s["z"][k]])
        scale = np.abs(Q).max()
        for j in range(len(q)):
            tau = pin.rnea(model, data, q[j], qd[j], qdd[j])
            assert np.abs(tau - Q[j]).max() <= 1e-10 * scale, ("pinocchio", law, k, j, tau, Q[j])
            pin.framesForwardKinematics(model, data, q[j])
            assert np.abs(data.oMf[tip].translation - P[j]).max() <= 1e-12, ("pinocchio P", law, k, j)
            md.qpos[:], md.qvel[:], md.qacc[:] = q[j], qd[j], qdd[j]
            mujoco.mj_inverse(mj, md)
            assert np.abs(md.qfrc_inverse - Q[j]).max() <= 1e-10 * scale, ("mujoco", law, k, j, md.qfrc_inverse, Q[j])
            assert np.abs(md.site_xpos[0] - P[j]).max() <= 1e-12, ("mujoco P", law, k, j)


def test_the_files_carry_the_arms_limits_and_reach():
    arm = {"limits": LIMITS}
    model = pin.buildModelFromXML(gnomon.arm_urdf(arm))
    assert list(model.names)[1:] == ["theta", "phi", "l"]
    assert np.allclose(model.lowerPositionLimit[1:], [0.0, 0.65]) and np.allclose(model.upperPositionLimit[1:], [np.pi / 2, 1.3])
    assert np.allclose(model.velocityLimit, LIMITS["velocity"]) and np.allclose(model.effortLimit, LIMITS["force"])
    assert abs(sum(i.mass for i in model.inertias) - (2.0 + 1.2 + 0.9)) < 1e-12
    mj = mujoco.MjModel.from_xml_string(gnomon.arm_mjcf(arm))
    assert [mj.joint(i).name for i in range(mj.njnt)] == ["theta", "phi", "l"]
    assert np.allclose(mj.jnt_range[2], [0.65, 1.3])


def test_an_mcap_trajectory_reads_back_as_ros2_messages_equal_to_the_csv(tmp_path):
    """`gnomon eval --out traj.mcap`: one JointState and one PointStamped topic per set, read
    back with the mcap and mcap-ros2-support packages (no gnomon), equal to the CSV of the same
    job value for value."""
    import csv
    import json
    import subprocess
    reader = pytest.importorskip("mcap.reader")
    decoder = pytest.importorskip("mcap_ros2.decoder")
    binary = _binary()
    job = tmp_path / "j.json"
    job.write_text(json.dumps({"angles": "deg", "samples": 60, "time": {"law": "rest-to-rest", "duration": 4.0},
                               "sets": [{"theta": [20, 60, 130, 170], "phi": [39, 51, 37, 38], "l": [1.0, 0.65, 0.9, 1.1]},
                                        {"theta": [0, 50, 120], "phi": [20, 35, 30], "l": [0.7, 1.2, 0.9], "id": 7}]}))
    for out in ("t.mcap", "t.csv"):
        r = subprocess.run([binary, "eval", "--job", str(job), "--out", str(tmp_path / out)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    rows = {}
    with open(tmp_path / "t.csv") as f:
        for row in csv.DictReader(f):
            rows.setdefault(int(row["set"]), []).append(row)
    seen = {}
    with open(tmp_path / "t.mcap", "rb") as f:
        for schema, channel, message, msg in reader.make_reader(f, decoder_factories=[decoder.DecoderFactory()]).iter_decoded_messages():
            set_id = int(channel.topic.split("/")[2].removeprefix("set_"))
            k = seen.setdefault(channel.topic, 0)
            seen[channel.topic] = k + 1
            row = rows[set_id][k]
            t = float(row["t"])
            assert message.log_time == round(t * 1e9)
            assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == round(t * 1e9)
            if schema.name == "sensor_msgs/msg/JointState":
                assert list(msg.name) == ["theta", "phi", "l"]
                assert list(msg.position) == [float(row[c]) for c in ("theta", "phi", "l")]
                assert list(msg.velocity) == [float(row[c]) for c in ("theta_d", "phi_d", "l_d")]
                assert list(msg.effort) == [float(row[c]) for c in ("q1", "q2", "q3")]
            else:
                assert schema.name == "geometry_msgs/msg/PointStamped" and msg.header.frame_id == "base"
                assert [msg.point.x, msg.point.y, msg.point.z] == [float(row[c]) for c in ("x", "y", "z")]
    assert seen == {f"/gnomon/set_{s}/{t}": 60 for s in (0, 7) for t in ("joint_states", "tip")}


def test_run_writes_the_same_mcap_as_the_cli(tmp_path):
    import json
    import subprocess
    binary = _binary()
    job = {"samples": 40, "sets": [{"theta": [0, 1, 2], "phi": [0.3, 0.5, 0.4], "l": [1.0, 1.1, 0.9]}]}
    path = tmp_path / "j.json"
    path.write_text(json.dumps(job))
    gnomon.run(job, out=tmp_path / "py.mcap", samples=False)
    r = subprocess.run([binary, "eval", "--job", str(path), "--out", str(tmp_path / "cli.mcap")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "py.mcap").read_bytes() == (tmp_path / "cli.mcap").read_bytes()


def _binary():
    """The gnomon binary the CLI tests run: $GNOMON_BIN, else the release build."""
    import os
    import pathlib
    repo = pathlib.Path(__file__).resolve().parents[2]
    return os.environ.get("GNOMON_BIN", str(repo / "target" / "release" / "gnomon"))


def _mcap_messages(path):
    """Every message of an .mcap file as (topic, schema name, log time, decoded message)."""
    reader = pytest.importorskip("mcap.reader")
    decoder = pytest.importorskip("mcap_ros2.decoder")
    with open(path, "rb") as f:
        return [(channel.topic, schema.name, message.log_time, msg)
                for schema, channel, message, msg in reader.make_reader(
                    f, decoder_factories=[decoder.DecoderFactory()]).iter_decoded_messages()]


def test_a_sweeps_best_trajectories_are_those_of_its_top_rows_stamped_from_the_start(tmp_path):
    """`sweep --top 3 --trajectories best.mcap --start-time S`: one topic pair for each of the
    three sets the ranking prints, no others; each joint state stamped S + t to the nanosecond
    (t from the CSV of the same trajectories); and each set's peak tip speed from those samples
    is its sweep row's peak_speed, so the trajectories are the ranked sets'."""
    import csv
    import subprocess
    binary = _binary()
    common = ["sweep", "--sets", "300", "--seed", "5", "--samples", "80", "--backend", "cpu", "--top", "3",
              "--by", "energy", "--quiet"]
    runs = {}
    for name, extra in (("best.mcap", ["--start-time", "1734520000.25"]), ("best.csv", [])):
        r = subprocess.run([binary, *common, "--out", str(tmp_path / f"s_{name}.csv"),
                            "--trajectories", str(tmp_path / name), *extra], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        runs[name] = r.stdout
    best = [int(line.split()[0]) for line in runs["best.mcap"].splitlines()[2:]]
    assert len(best) == 3 and runs["best.csv"] == runs["best.mcap"]
    with open(tmp_path / "s_best.csv.csv") as f:
        summary = {int(r["set"]): r for r in csv.DictReader(f)}
    rows = {}
    with open(tmp_path / "best.csv") as f:
        for row in csv.DictReader(f):
            rows.setdefault(int(row["set"]), []).append(row)
    assert sorted(rows) == sorted(best)
    for s in best:
        speed = max(np.hypot(np.hypot(float(r["vx"]), float(r["vy"])), float(r["vz"])) for r in rows[s])
        assert abs(speed - float(summary[s]["peak_speed"])) <= 1e-12 * speed
    start_ns = 1734520000 * 10**9 + 250_000_000
    seen = {}
    for topic, schema, log_time, msg in _mcap_messages(tmp_path / "best.mcap"):
        set_id = int(topic.split("/")[2].removeprefix("set_"))
        k = seen.setdefault(topic, 0)
        seen[topic] = k + 1
        row = rows[set_id][k]
        assert log_time == start_ns + round(float(row["t"]) * 1e9)
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == log_time
        if schema == "sensor_msgs/msg/JointState":
            assert list(msg.position) == [float(row[c]) for c in ("theta", "phi", "l")]
            assert list(msg.effort) == [float(row[c]) for c in ("q1", "q2", "q3")]
    assert seen == {f"/gnomon/set_{s}/{t}": 80 for s in best for t in ("joint_states", "tip")}


def test_run_stamps_an_mcap_from_its_start_time_as_the_cli_does(tmp_path):
    import json
    import subprocess
    binary = _binary()
    job = {"samples": 30, "sets": [{"theta": [0, 1, 2], "phi": [0.3, 0.5, 0.4], "l": [1.0, 1.1, 0.9]}]}
    path = tmp_path / "j.json"
    path.write_text(json.dumps(job))
    gnomon.run(job, out=tmp_path / "py.mcap", samples=False, start_time=np.float64(1700000000.5))
    r = subprocess.run([binary, "eval", "--job", str(path), "--out", str(tmp_path / "cli.mcap"),
                        "--start-time", "1700000000.5"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "py.mcap").read_bytes() == (tmp_path / "cli.mcap").read_bytes()
    first = _mcap_messages(tmp_path / "py.mcap")[0]
    assert first[2] == 1700000000 * 10**9 + 500_000_000  # t = 0 at the start
    with pytest.raises(gnomon.InputError, match="start_time"):
        gnomon.run(job, out=tmp_path / "x.mcap", samples=False, start_time=float("nan"))
    with pytest.raises(gnomon.InputError, match="2038"):
        gnomon.run(job, out=tmp_path / "x.mcap", samples=False, start_time=3e9)
