"""The servo loop end to end on a kinematic rig (rendered pixels -> features -> law -> joints), its
bad-input rules, and the whole Pick state machine."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from picker_core.kinematics import UnreachableError
from picker_core.motion.profile import LineProfile, trapezoid_time
from picker_core.servo.features import HandFeatureParams, hand_features
from picker_core.servo.laws import gains_with, make_controller
from picker_core.servo.loop import LoopParams, Phase, ServoLoop
from picker_core.servo.mapping import achieved_camera_twist
from picker_core.servo.pick import (
    PickParams,
    detach_configuration,
    home_configuration,
    plan_for_target,
    store_configuration,
)
from picker_core.servo.pick_fsm import (
    CANCELED,
    DROPPED,
    G_ARMED,
    G_FAULT,
    G_HOLDING,
    G_OPEN,
    GRIP_FAILED,
    LOST_TARGET,
    OK,
    JointMove,
    PickInputs,
    PickPhase,
    PickSequencer,
    SequencerParams,
    StowMove,
)
from picker_core.servo.rig import KinematicRig, render_sphere
from picker_core.servo.types import ImageFeatures
from servo_fixtures import GEOM, HAND

DT = 1.0 / 30.0
FRUIT = np.array([0.06, -0.41, 0.95])
ESTIMATE = FRUIT + np.array([0.008, 0.010, -0.006])  # the global estimate is off by ~1.4 cm


def pre_position(est: np.ndarray = ESTIMATE) -> np.ndarray:
    return np.asarray(plan_for_target(GEOM, est, 0.07, PickParams()).solutions[0].q)


def run_servo(name: str, seed: int = 0, t_max: float = 6.0,
              estimate: np.ndarray = ESTIMATE) -> tuple[Phase, float, KinematicRig, float]:
    rig = KinematicRig(GEOM, HAND, FRUIT, 0.035, pre_position(estimate))
    loop = ServoLoop(GEOM, HAND, make_controller(name, HAND), estimate)
    loop.start(0.0)
    rng = np.random.default_rng(seed)
    anchor = loop.predicted_uv(rig.q)
    t, max_ratio = 0.0, 0.0
    phase = loop.phase
    for _ in range(int(t_max / DT)):
        ho = hand_features(rig.image(rng, 2.0), HAND, HandFeatureParams(), anchor, 0.07, t)
        if ho.features is not None:
            anchor = (ho.features.u, ho.features.v)
        st = loop.step(t, rig.q, DT, ho.features, t, rig.beam_blocked(), ho.fills_view)
        max_ratio = max(max_ratio, float(np.max(np.abs(st.joint_velocity) / GEOM.max_speed_array)))
        phase = st.phase
        if phase in (Phase.CONTACT, Phase.LOST, Phase.TIMEOUT):
            break
        rig.step(st.joint_velocity, DT)
        t += DT
    return phase, t, rig, max_ratio


@pytest.mark.parametrize("name", ["shi_p", "mehta_exp", "mehta_tsmc"])
def test_each_law_centres_the_fruit_and_stops_on_the_beam(name: str) -> None:
    phase, t, rig, max_ratio = run_servo(name)
    c = rig.contact()
    assert phase == Phase.CONTACT, f"{name} ended in {phase}"
    assert c.centring_error_m < 0.003  # the servo goal: median centring error <= 3 mm
    assert abs(c.stop_error_m) < 0.004  # stopped within a control step of the 1 cm trigger
    assert not c.knocked
    assert t < 4.0
    assert max_ratio <= 1.0 + 1e-9  # commanded speeds never exceed the limits


@pytest.mark.parametrize("name", ["shi_p", "mehta_exp", "mehta_tsmc"])
def test_a_global_estimate_short_in_depth_still_ends_on_the_beam(name: str) -> None:
    # The estimate lies 8 cm in front of the fruit (towards the arm; the fixed camera's size-prior depth is
    # that far off at 2 m): the camera passes its depth before the fruit fills the view. The loop goes on
    # straight along the optical axis (blind approach) instead of failing on a depth estimate <= 0, which
    # the mehta_* laws cannot use.
    phase, _t, rig, _ = run_servo(name, estimate=FRUIT + np.array([0.0, 0.08, 0.0]))
    assert phase == Phase.CONTACT, f"{name} ended in {phase}"
    c = rig.contact()
    assert c.centring_error_m < 0.01 and not c.knocked


def test_hand_features_find_the_sphere_centre_even_when_cut_by_the_border() -> None:
    for centre in ([0.01, -0.005, 0.12], [0.045, 0.02, 0.07]):  # whole / cut by the right border
        c = np.array(centre)
        img = render_sphere(HAND, c, 0.035)
        ho = hand_features(img, HAND, HandFeatureParams(), None, 0.07)
        assert ho.features is not None
        uv = HAND.project(c)[0]
        assert math.hypot(ho.features.u - uv[0], ho.features.v - uv[1]) < 1.5
        assert ho.range_m == pytest.approx(float(np.linalg.norm(c)), rel=0.03)
    close = render_sphere(HAND, [0, 0, 0.045], 0.035)  # 1 cm from the surface: the view is all fruit
    ho = hand_features(close, HAND, HandFeatureParams(), None)
    assert ho.fills_view and ho.features is None


def loop_at_pre_position(name: str = "mehta_tsmc") -> tuple[ServoLoop, np.ndarray]:
    loop = ServoLoop(GEOM, HAND, make_controller(name, HAND), ESTIMATE, LoopParams())
    loop.start(0.0)
    return loop, pre_position()


def test_nan_features_are_ignored_and_silence_stops_the_arm() -> None:
    loop, q = loop_at_pre_position()
    good = ImageFeatures(u=170.0, v=110.0, area=20000.0)
    st = loop.step(0.0, q, DT, good, 0.0, False)
    assert np.any(st.joint_velocity != 0)
    bad = ImageFeatures(u=math.nan, v=110.0, area=20000.0)
    st = loop.step(0.03, q, DT, bad, 0.03, False)
    assert st.note == "nan_features" and np.all(st.joint_velocity == 0) and st.phase == Phase.SERVO
    # Hand camera silent for more than 0.3 s: zero velocities, whatever the features say.
    st = loop.step(0.40, q, DT, good, 0.05, False)
    assert st.note == "camera_silent" and np.all(st.joint_velocity == 0)
    st = loop.step(0.41, q, DT, good, 0.40, False)
    assert st.note != "camera_silent" and np.any(st.joint_velocity != 0)


def test_target_unseen_for_more_than_a_second_is_lost() -> None:
    loop, q = loop_at_pre_position()
    t = 0.0
    loop.step(t, q, DT, ImageFeatures(u=170.0, v=110.0, area=2e4), t, False)
    phase = loop.phase
    while t < 1.2:
        t += DT
        st = loop.step(t, q, DT, None, t, False)
        phase = st.phase
        assert np.all(st.joint_velocity == 0)
    assert phase == Phase.LOST
    assert loop.step(t + DT, q, DT, None, t, False).phase == Phase.LOST  # terminal until restarted
    loop.start(t + DT)
    assert loop.phase == Phase.ROTATION and loop.reruns == 1


def test_rotation_stage_points_the_camera_at_the_estimate() -> None:
    loop, q = loop_at_pre_position("mehta_exp")
    rig = KinematicRig(GEOM, HAND, FRUIT, 0.035, q + np.array([0.0, 0.12, 0.05, 0.0, -0.08]))
    t = 0.0
    for _ in range(90):
        st = loop.step(t, rig.q, DT, None, t, False)
        if loop.phase != Phase.ROTATION:
            break
        rig.step(st.joint_velocity, DT)
        t += DT
    assert loop.phase == Phase.SERVO
    e = loop.estimate_cam(rig.q)
    assert math.atan2(math.hypot(e[0], e[1]), e[2]) <= LoopParams().rotation_tol_rad + 1e-9


# ------------------------------------------------------------------------------------------- Pick FSM


class FakeRobot:
    """Joints follow trajectories instantly and velocities exactly; the gripper is scripted by the test."""

    def __init__(self, q: np.ndarray) -> None:
        self.q = q.copy()
        self.gripper = G_OPEN
        self.trajectories: list[np.ndarray] = []
        self.arm_calls: list[bool] = []
        self.releases = 0

    def apply(self, out) -> None:  # noqa: ANN001
        if out.trajectory is not None:
            self.q = out.trajectory.target.copy()
            self.trajectories.append(out.trajectory.target)
        if out.joint_velocity is not None:
            self.q = self.q + out.joint_velocity * DT
        if out.arm_gripper is not None:
            self.arm_calls.append(out.arm_gripper)
            if out.arm_gripper:
                self.gripper = G_ARMED
        if out.release_gripper:
            self.releases += 1
            self.gripper = G_OPEN


def inputs(robot: FakeRobot, t: float, seen: bool = True, beam: bool = False) -> PickInputs:
    f = ImageFeatures(u=HAND.cx + 3, v=HAND.cy - 2, area=3e4) if seen else None
    return PickInputs(q=robot.q, features=f, last_image_t=t, fills_view=False, beam_blocked=beam,
                      gripper_state=robot.gripper)


def test_pick_sequence_runs_every_phase_to_ok() -> None:
    params = SequencerParams(stow_after_pick=False)  # the Pick retreats home itself
    seq = PickSequencer(GEOM, HAND, make_controller("mehta_tsmc", HAND), ESTIMATE, 0.07, params)
    robot = FakeRobot(GEOM.mid_configuration())
    phases: list[PickPhase] = []
    t = 0.0
    out = None
    for k in range(400):
        beam = seq.phase == PickPhase.SERVO and k > 20
        out = seq.tick(t, inputs(robot, t, beam=beam))
        robot.apply(out)
        if seq.phase == PickPhase.GRASP and robot.gripper == G_ARMED:
            robot.gripper = G_HOLDING  # the gripper node closed on the beam
        if not phases or phases[-1] != out.phase:
            phases.append(out.phase)
        if out.result is not None:
            break
        t += DT
    assert out is not None and out.result is not None and out.result[0] == OK
    assert phases[:3] == [PickPhase.PRE_POSITION, PickPhase.SERVO, PickPhase.GRASP]
    for p in (PickPhase.DETACH, PickPhase.STORE, PickPhase.RELEASE, PickPhase.RETREAT, PickPhase.DONE):
        assert p in phases
    assert robot.arm_calls == [True] and robot.releases == 1
    assert len(robot.trajectories) == 3  # pre-position, detach+store (one trajectory), retreat
    np.testing.assert_allclose(robot.trajectories[0], seq.q_pre)


def run_pick(seq: PickSequencer, robot: FakeRobot, t: float = 0.0) -> tuple[list[PickPhase], float]:
    """Tick `seq` to its result on the fake robot (beam after 20 servo steps); (phases, end time)."""
    phases: list[PickPhase] = []
    for k in range(400):
        out = seq.tick(t, inputs(robot, t, beam=seq.phase == PickPhase.SERVO and k > 20))
        robot.apply(out)
        if seq.phase == PickPhase.GRASP and robot.gripper == G_ARMED:
            robot.gripper = G_HOLDING
        if not phases or phases[-1] != out.phase:
            phases.append(out.phase)
        if out.result is not None:
            return phases, t
        t += DT
    raise AssertionError(f"no result after 400 steps, phases {phases}")


def test_without_retreat_the_pick_ends_over_the_bin_and_the_stow_goes_home() -> None:
    params = SequencerParams(stow_after_pick=True)
    seq = PickSequencer(GEOM, HAND, make_controller("mehta_tsmc", HAND), ESTIMATE, 0.07, params)
    robot = FakeRobot(GEOM.mid_configuration())
    phases, t = run_pick(seq, robot)
    assert seq.result is not None and seq.result[0] == OK
    assert PickPhase.RETREAT not in phases and phases[-2:] == [PickPhase.RELEASE, PickPhase.DONE]
    assert len(robot.trajectories) == 2 and robot.releases == 1  # pre-position, detach+store
    q_bin = robot.q.copy()
    # The caller's stow: one trajectory to the home pose on the fruit's side, at the lift where it is.
    stow = StowMove(GEOM, seq.side, q_bin, params)
    home = home_configuration(GEOM, seq.side, float(q_bin[0]), params.pick)
    np.testing.assert_allclose(stow.target, home)
    first = stow.tick(t, robot.q)
    assert first is not None and first.duration_s >= params.min_move_time_s
    np.testing.assert_allclose(first.target, home)
    assert stow.finished is None
    robot.q = first.target.copy()
    assert stow.tick(t + DT, robot.q) is None and stow.finished == "home"
    # The next pick starts from wherever the arm is (here over the bin, as when a goal comes during the stow).
    robot2 = FakeRobot(q_bin)
    seq2 = PickSequencer(GEOM, HAND, make_controller("mehta_tsmc", HAND), ESTIMATE, 0.07, params)
    _phases2, _t2 = run_pick(seq2, robot2)
    assert seq2.result is not None and seq2.result[0] == OK
    np.testing.assert_allclose(robot2.trajectories[0], seq2.q_pre)


def test_a_stow_that_never_arrives_times_out_after_resending() -> None:
    params = SequencerParams(stow_after_pick=True)
    q = GEOM.mid_configuration()
    stow = StowMove(GEOM, -1.0, q, params)
    sent = [stow.tick(0.0, q)]
    t = 0.0
    while stow.finished is None and t < 30.0:  # the joints never move
        t += DT
        sent.append(stow.tick(t, q))
    assert stow.finished == "timeout"
    assert sum(x is not None for x in sent) == 1 + params.max_resends
    planned = sent[0].duration_s if sent[0] is not None else math.nan
    assert planned + params.move_timeout_margin_s <= t <= planned + params.move_timeout_margin_s + 2 * DT
    assert stow.tick(t + 1.0, None) is None


def test_unreachable_goal_fails_before_any_motion() -> None:
    with pytest.raises(UnreachableError, match="reach"):
        PickSequencer(GEOM, HAND, make_controller("shi_p", HAND), [0.0, 1.4, 1.0], 0.07)


def test_lost_target_reruns_the_rotation_stage_once_then_gives_up() -> None:
    seq = PickSequencer(GEOM, HAND, make_controller("mehta_exp", HAND), ESTIMATE, 0.07)
    robot = FakeRobot(GEOM.mid_configuration())
    t, out = 0.0, None
    for _ in range(300):
        out = seq.tick(t, inputs(robot, t, seen=False))
        robot.apply(out)
        if out.result is not None:
            break
        t += DT
    assert out is not None and out.result is not None and out.result[0] == LOST_TARGET
    assert len(robot.trajectories) == 2  # the pre-position, then its one re-run
    # Armed for each servo stage, disarmed for the swing back to the pre-position and at the end.
    assert robot.arm_calls == [True, False, True, False]
    assert 2.0 < t < 5.0


def test_cancel_stops_the_arm_in_any_phase() -> None:
    seq = PickSequencer(GEOM, HAND, make_controller("shi_p", HAND), ESTIMATE, 0.07)
    robot = FakeRobot(GEOM.mid_configuration())
    for k in range(5):
        robot.apply(seq.tick(k * DT, inputs(robot, k * DT)))
    assert seq.phase == PickPhase.SERVO
    out = seq.cancel()
    assert out.result is not None and out.result[0] == CANCELED
    assert out.joint_velocity is not None and np.all(out.joint_velocity == 0)
    assert seq.tick(1.0, inputs(robot, 1.0)).result == out.result  # stays finished


def test_grip_failure_slip_and_drop_are_reported() -> None:
    seq = PickSequencer(GEOM, HAND, make_controller("mehta_tsmc", HAND), ESTIMATE, 0.07)
    robot = FakeRobot(GEOM.mid_configuration())
    t, out = 0.0, None
    for _ in range(200):  # contact, but the gripper never reports HOLDING
        out = seq.tick(t, inputs(robot, t, beam=seq.phase == PickPhase.SERVO))
        robot.apply(out)
        if out.result is not None:
            break
        t += DT
    assert out is not None and out.result is not None and out.result[0] == GRIP_FAILED
    for lost_in, code in ((PickPhase.DETACH, GRIP_FAILED), (PickPhase.STORE, DROPPED)):
        # Lost while pulling: a slip off a fruit still on its plant; lost on the way to the bin: a drop.
        seq = PickSequencer(GEOM, HAND, make_controller("mehta_tsmc", HAND), ESTIMATE, 0.07)
        robot = FakeRobot(GEOM.mid_configuration())
        t = 0.0
        for _ in range(400):
            out = seq.tick(t, inputs(robot, t, beam=seq.phase == PickPhase.SERVO))
            robot.apply(out)
            if seq.phase == PickPhase.GRASP:
                robot.gripper = G_HOLDING
            if seq.phase == lost_in and robot.trajectories:
                robot.gripper = G_FAULT
            if out.result is not None:
                break
            t += DT
        assert out.result is not None and out.result[0] == code, (lost_in, out.result)


def test_stale_features_do_not_move_the_arm() -> None:
    loop, q = loop_at_pre_position()
    f = ImageFeatures(u=175.0, v=110.0, area=2e4, stamp_s=0.0)
    assert np.any(loop.step(0.05, q, DT, f, 0.05, False).joint_velocity != 0)  # 50 ms old: used
    st = loop.step(0.25, q, DT, f, 0.25, False)  # the same image 250 ms later: a slow camera
    assert st.note == "stale_features" and np.all(st.joint_velocity == 0) and st.phase == Phase.SERVO


def test_a_lost_trajectory_is_sent_again() -> None:
    seq = PickSequencer(GEOM, HAND, make_controller("shi_p", HAND), ESTIMATE, 0.07)
    q = GEOM.mid_configuration()
    sent = 0
    for k in range(40):  # the robot ignores every trajectory: the joints never move
        out = seq.tick(k * DT, PickInputs(q=q, features=None, last_image_t=k * DT, fills_view=False,
                                          beam_blocked=False, gripper_state=G_OPEN))
        sent += out.trajectory is not None
    assert sent == 3  # the first one and two re-sends (SequencerParams.max_resends)
    assert seq.phase == PickPhase.PRE_POSITION and seq.result is None


def test_a_gripper_restarting_during_grasp_and_release_is_waited_for_and_the_release_requested_again() -> None:
    """gripper/state silent (None) for 5 s after contact, longer than grasp_timeout_s, then HOLDING: the
    grasp goes on; the first release request is lost (the gripper stays HOLDING): it is sent again."""
    params = SequencerParams(stow_after_pick=True)
    seq = PickSequencer(GEOM, HAND, make_controller("mehta_tsmc", HAND), ESTIMATE, 0.07, params)
    robot = FakeRobot(GEOM.mid_configuration())
    t, t_contact, releases_seen = 0.0, None, 0
    out = None
    for k in range(2000):
        inp = inputs(robot, t, beam=seq.phase == PickPhase.SERVO and k > 20)
        if seq.phase == PickPhase.GRASP:
            t_contact = t if t_contact is None else t_contact
            silent = t - t_contact < 5.0
            inp = replace(inp, gripper_state=None if silent else G_HOLDING)
        out = seq.tick(t, inp)
        if out.release_gripper:
            releases_seen += 1
            out = replace(out, release_gripper=releases_seen >= 2)  # the first request never arrives
        robot.apply(out)
        if seq.phase in (PickPhase.DETACH, PickPhase.STORE) or (seq.phase == PickPhase.RELEASE and releases_seen < 2):
            robot.gripper = G_HOLDING
        if out.result is not None:
            break
        t += DT
    assert out is not None and out.result is not None and out.result[0] == OK, out.result
    assert releases_seen == 2 and robot.releases == 1


def test_a_gripper_that_never_comes_back_fails_the_grasp_after_the_bound() -> None:
    params = SequencerParams(stow_after_pick=True)
    seq = PickSequencer(GEOM, HAND, make_controller("mehta_tsmc", HAND), ESTIMATE, 0.07, params)
    robot = FakeRobot(GEOM.mid_configuration())
    t, out = 0.0, None
    for k in range(3000):
        inp = inputs(robot, t, beam=seq.phase == PickPhase.SERVO and k > 20)
        if seq.phase == PickPhase.GRASP:
            inp = replace(inp, gripper_state=None)
        out = seq.tick(t, inp)
        robot.apply(out)
        if out.result is not None:
            break
        t += DT
    assert out is not None and out.result is not None and out.result[0] == GRIP_FAILED
    assert "silent" in out.result[1]


def test_moves_are_minimum_time_profiles_within_the_joint_limits() -> None:
    params = SequencerParams()
    move = JointMove(GEOM, params)
    q0 = GEOM.mid_configuration()
    q1 = q0 + np.array([0.05, 0.8, -0.2, 0.1, 0.3])
    path = move.start(0.0, q0, q1)
    np.testing.assert_allclose(path.target, q1)
    assert all(b > a for a, b in zip(path.times_s, path.times_s[1:]))
    v, a = GEOM.max_speed_array, GEOM.max_accel_array
    assert a is not None
    # No faster than the slowest joint's own trapezoid, and not slower than the line profile needs.
    assert path.duration_s >= max(trapezoid_time(d, vj, aj) for d, vj, aj in zip(q1 - q0, v, a)) - 1e-9
    assert path.duration_s == pytest.approx(LineProfile.plan(q0, q1, v, a).duration_s)
    ts = np.array([0.0, *path.times_s])
    qs = np.array([q0, *path.points])
    speed = np.abs(np.diff(qs, axis=0)) / np.diff(ts)[:, None]
    assert np.all(speed <= v * (1 + 1e-9))
    # A detach-sized move (7 cm pull, the wrist bent 0.35 rad) takes what the limits need, not a fixed floor.
    short = move.path(q0, q0 + np.array([0.0, 0.0, 0.06, -0.05, 0.35]))
    assert short.duration_s == pytest.approx(trapezoid_time(0.35, v[4], a[4])) and short.duration_s < 0.45
    # Slower fractions slow the move down.
    slow = JointMove(GEOM, SequencerParams(trajectory_speed_fraction=0.5, trajectory_accel_fraction=0.5))
    assert slow.path(q0, q1).duration_s > 1.5 * path.duration_s


def _follow(path, t0: float, t: float, q0: np.ndarray) -> np.ndarray:  # noqa: ANN001
    """The joints on `path` (sent at t0 from q0) at time t, linear between its points."""
    ts = np.array([0.0, *path.times_s])
    qs = np.array([q0, *path.points])
    return np.array([np.interp(t - t0, ts, qs[:, j]) for j in range(qs.shape[1])])


@pytest.mark.parametrize("one_move", [True, False])
def test_detach_and_store_as_one_trajectory_pass_the_detach_pose_without_settling(one_move: bool) -> None:
    params = SequencerParams(detach_store_one_move=one_move)
    seq = PickSequencer(GEOM, HAND, make_controller("mehta_tsmc", HAND), ESTIMATE, 0.07, params)
    q_contact = GEOM.mid_configuration()
    seq._contact_q = q_contact.copy()  # as the servo leaves it at contact
    seq._goto(PickPhase.DETACH, 0.0)
    q_detach = detach_configuration(GEOM, q_contact, params.pick)
    q_store = store_configuration(GEOM, seq.side, params.pick, float(q_detach[0]), seq.store_slot,
                                  q_from=q_detach)
    move = JointMove(GEOM, params)
    t_pull, t_swing = move.duration(q_contact, q_detach), move.duration(q_detach, q_store)
    q, t, sent, path, t_sent, q_sent = q_contact.copy(), 0.0, [], None, 0.0, q_contact.copy()
    phases: list[tuple[float, PickPhase]] = []
    while seq.phase in (PickPhase.DETACH, PickPhase.STORE) and t < 5.0:
        out = seq.tick(t, PickInputs(q=q, features=None, last_image_t=t, fills_view=False, beam_blocked=False,
                                     gripper_state=G_HOLDING))
        if out.trajectory is not None:
            path, t_sent, q_sent = out.trajectory, t, q.copy()
            sent.append(path)
        if not phases or phases[-1][1] != out.phase:
            phases.append((t, out.phase))
        t += DT
        q = _follow(path, t_sent, t, q_sent) if path is not None else q
    assert seq.phase == PickPhase.RELEASE and seq.result is None
    np.testing.assert_allclose(q, q_store, atol=params.position_tolerance)
    t_store = next(tp for tp, ph in phases if ph == PickPhase.STORE)
    t_release = next(tp for tp, ph in phases if ph == PickPhase.RELEASE)
    if one_move:
        # One trajectory: the pull to the detach pose, then the swing to the bin from there.
        assert len(sent) == 1
        k = int(np.argmin(np.abs(np.array(sent[0].times_s) - t_pull)))
        assert sent[0].times_s[k] == pytest.approx(t_pull)
        np.testing.assert_allclose(sent[0].points[k], q_detach, atol=1e-9)
        assert sent[0].duration_s == pytest.approx(t_pull + t_swing)
        assert t_store == pytest.approx(t_pull, abs=DT + 1e-9)
        ts = np.array([0.0, *sent[0].times_s])
        qs = np.array([q_contact, *sent[0].points])
        speed = np.abs(np.diff(qs, axis=0)) / np.diff(ts)[:, None]
        assert np.all(speed <= GEOM.max_speed_array * (1 + 1e-9))
    else:
        assert len(sent) == 2
    # Both ways the swing to the bin follows the whole pull; one trajectory saves the settling in between.
    assert t_release >= t_pull + t_swing - 0.1
    if one_move:
        assert t_release <= t_pull + t_swing + 2 * DT + 1e-9


def test_a_lost_detach_and_store_trajectory_is_resent_through_the_detach_pose() -> None:
    params = SequencerParams()
    move = JointMove(GEOM, params)
    q0 = GEOM.mid_configuration()
    via = q0 + np.array([0.0, 0.0, 0.05, -0.04, 0.35])
    target = q0 + np.array([0.0, 1.2, 0.2, -0.2, -1.0])
    first = move.start(0.0, q0, target, via=(via,))
    assert any(np.allclose(p, via) for p in first.points)
    # The joints never move (the command was lost): the resend still pulls out through the detach pose.
    state, again = move.update(params.stall_resend_s + 0.01, q0)
    assert state == "moving" and again is not None
    assert any(np.allclose(p, via) for p in again.points)
    np.testing.assert_allclose(again.target, target)
    # Past the via point a resend goes straight to the target.
    move.passed_via()
    move.update(0.5, via)
    _state, third = move.update(0.5 + params.stall_resend_s + 0.01, via)
    assert third is not None and not any(np.allclose(p, via) for p in third.points)


def test_the_approach_brakes_to_the_blind_speed_before_contact() -> None:
    params = LoopParams()
    loop = ServoLoop(GEOM, HAND, make_controller("mehta_tsmc", HAND), ESTIMATE, params, contact_depth_m=0.045,
                     fruit_radius_m=0.035)
    # Constant deceleration down to blind_speed at the margin before the contact depth; no cap beyond.
    at_margin = 0.045 + params.approach_brake_margin_m
    assert loop.approach_speed_cap(at_margin) == pytest.approx(params.blind_speed)
    assert loop.approach_speed_cap(0.03) == pytest.approx(params.blind_speed)
    # With room r before the margin, the capped speed v run for the latency and then braked stops inside r.
    for room in (0.01, 0.02, 0.05, 0.2):
        v = loop.approach_speed_cap(at_margin + room)
        travel = v * params.approach_latency_s + (v**2 - params.blind_speed**2) / (2 * params.approach_decel_mps2)
        assert v > params.blind_speed and travel == pytest.approx(room)
    # Closer than blind_speed * latency before the margin: the blind speed itself.
    assert loop.approach_speed_cap(at_margin + 0.005) == pytest.approx(params.blind_speed)
    no_latency = ServoLoop(GEOM, HAND, make_controller("mehta_tsmc", HAND), ESTIMATE,
                           LoopParams(approach_latency_s=0.0), contact_depth_m=0.045, fruit_radius_m=0.035)
    assert no_latency.approach_speed_cap(at_margin + 0.05) == pytest.approx(
        math.sqrt(params.blind_speed**2 + 2 * params.approach_decel_mps2 * 0.05))
    # 2.5 cm before the margin the arm may not come at the beam faster than 0.15 m/s with the default latency.
    assert loop.approach_speed_cap(at_margin + 0.025) < 0.15
    off = ServoLoop(GEOM, HAND, make_controller("mehta_tsmc", HAND), ESTIMATE, LoopParams(approach_decel_mps2=0.0))
    assert off.approach_speed_cap(0.05) == math.inf
    # The apparent size ranges the fruit: a 3.5 cm radius filling a disc of radius fx * 0.035 / 0.10 px is 10 cm off.
    r_px = HAND.fx * 0.035 / 0.10
    feats = ImageFeatures(u=HAND.cx, v=HAND.cy, area=math.pi * r_px**2)
    assert loop.size_depth(feats) == pytest.approx(0.10)


def run_approach(gains: dict[str, float], params: LoopParams) -> tuple[Phase, float, KinematicRig, list[float]]:
    """mehta_tsmc from the pre-position to the beam on the rig: (phase, time, rig, the camera's speed along its
    optical axis at every step, m/s)."""
    rig = KinematicRig(GEOM, HAND, FRUIT, 0.035, pre_position())
    law = make_controller("mehta_tsmc", HAND, gains_with("mehta_tsmc", gains))
    loop = ServoLoop(GEOM, HAND, law, ESTIMATE, params, contact_depth_m=0.045, fruit_radius_m=0.035)
    loop.start(0.0)
    anchor, t, speeds, phase = loop.predicted_uv(rig.q), 0.0, [], loop.phase
    rng = np.random.default_rng(0)
    for _ in range(int(6.0 / DT)):
        ho = hand_features(rig.image(rng, 2.0), HAND, HandFeatureParams(), anchor, 0.07, t)
        if ho.features is not None:
            anchor = (ho.features.u, ho.features.v)
        st = loop.step(t, rig.q, DT, ho.features, t, rig.beam_blocked(), ho.fills_view)
        phase = st.phase
        if phase in (Phase.CONTACT, Phase.LOST, Phase.TIMEOUT):
            break
        speeds.append(float(achieved_camera_twist(GEOM, rig.q, st.joint_velocity)[2]))
        rig.step(st.joint_velocity, DT)
        t += DT
    return phase, t, rig, speeds


def test_a_fast_approach_meets_the_beam_at_the_blind_speed() -> None:
    """The law far out at its fastest, the last centimetres braked: the camera meets the beam no faster than
    the blind speed, and the approach takes under three quarters of the time of the slow law without the brake
    (the brake's latency allowance costs the rest)."""
    params = LoopParams()
    phase, t, rig, speeds = run_approach({}, params)
    assert phase == Phase.CONTACT and not rig.contact().knocked
    assert speeds[-1] <= params.blind_speed * 1.05 and max(speeds) > 4 * params.blind_speed
    slow_phase, t_slow, _rig, _ = run_approach({"lam_z": 0.25}, LoopParams(blind_speed=0.03, approach_decel_mps2=0.0))
    assert slow_phase == Phase.CONTACT and t < 0.75 * t_slow, f"fast approach {t:.2f} s vs slow {t_slow:.2f} s"
