"""Camera positioning of the Intelligent Space: frames, latency, noise, link losses, odometry."""

import itertools
import json
import math
from dataclasses import replace

import pytest

from wmr_cosim.core.errors import ParameterError
from wmr_cosim.core.positioning import (SOURCE_CAMERA, SOURCE_HOLD, SOURCE_ODOMETRY, CameraPositioning,
                                        PositioningParameters, gaussian, quantize, splitmix64, uniform)

H = 0.1


def drive(params, poses, rates=None, start=None):
    """Step a positioning through ``poses`` (one (x, y, theta) per step); return its outputs."""
    cam = start or CameraPositioning(params)
    if start is None:
        cam.initialize(*poses[0])
    out = []
    for k, pose in enumerate(poses):
        v, w = rates[k] if rates else (0.0, 0.0)
        out.append(cam.step(k * params.h, *pose, v, w))
    return out


def line(n, speed=0.1, heading=0.3):
    """Poses of a straight walk: step k at k h along ``heading``."""
    return [(k * H * speed * math.cos(heading), k * H * speed * math.sin(heading), heading) for k in range(n)]


# -- the random numbers ---------------------------------------------------------------------------

def test_splitmix64_gives_the_reference_outputs():
    # Rosetta Code, "Pseudo-random numbers/Splitmix64": the first five outputs for seed 1234567.
    expected = [6457827717110365317, 3203168211198807973, 9817491932198370423,
                4593380528125082431, 16408922859458223821]
    assert [splitmix64(1234567, n) for n in range(1, 6)] == expected


def test_gaussian_draws_have_unit_variance_and_uniforms_stay_inside():
    n = 20000
    g = [gaussian(7, 1, i) for i in range(n)]
    mean = sum(g) / n
    var = sum((x - mean) ** 2 for x in g) / (n - 1)
    assert abs(mean) < 4.0 / math.sqrt(n)
    assert abs(var - 1.0) < 4.0 * math.sqrt(2.0 / n)
    u = [uniform(7, 2, i) for i in range(n)]
    assert 0.0 < min(u) and max(u) < 1.0
    assert abs(sum(u) / n - 0.5) < 4.0 * math.sqrt(1.0 / 12.0 / n)


# -- the camera ---------------------------------------------------------------------------------

@pytest.mark.parametrize("value, step, expected", [
    (0.014, 0.01, 0.01), (0.016, 0.01, 0.02), (-0.016, 0.01, -0.02), (0.25, 0.5, 0.5), (-0.25, 0.5, 0.0),
    (1.234, 0.0, 1.234),
])
def test_quantizer_is_mid_tread(value, step, expected):
    assert quantize(value, step) == pytest.approx(expected, abs=1e-15)


def test_an_ideal_camera_gives_the_true_pose():
    poses = line(50)
    out = drive(PositioningParameters(), poses)
    assert [o[:3] for o in out] == poses
    assert {(o[3], o[4]) for o in out} == {(1, SOURCE_CAMERA)}


@pytest.mark.parametrize("n_frame, latency", [(1, 3), (3, 0), (3, 2)])
def test_latency_is_an_exact_delay_of_whole_camera_samples(n_frame, latency):
    poses = [(0.1 * k, -0.05 * k, 0.01 * k) for k in range(40)]
    params = PositioningParameters(camera_period=n_frame * H, latency=latency, quantization_position=0.02)
    out = drive(params, poses)
    for k, o in enumerate(out):
        taken = max(0, n_frame * (k // n_frame - latency))  # before t_0 the robot stood at its start
        x, y, theta = poses[taken]
        assert o[:3] == (pytest.approx(quantize(x, 0.02), abs=1e-12), pytest.approx(quantize(y, 0.02), abs=1e-12),
                         theta)


def test_noise_is_seeded_and_has_the_given_spread():
    poses = [(1.0, 2.0, 0.5)] * 3000
    params = PositioningParameters(sigma_position=0.03, sigma_heading=0.01, seed=5)
    a = drive(params, poses)
    assert a == drive(params, poses)
    assert a != drive(replace(params, seed=6), poses)
    ex = [o[0] - 1.0 for o in a]
    et = [o[2] - 0.5 for o in a]
    rms = lambda e: math.sqrt(sum(v * v for v in e) / len(e))  # noqa: E731
    assert rms(ex) == pytest.approx(0.03, rel=0.08)
    assert rms(et) == pytest.approx(0.01, rel=0.08)


def test_the_state_restores_exactly_after_a_json_round_trip():
    params = PositioningParameters(camera_period=0.3, latency=2, sigma_position=0.02, sigma_heading=0.01, seed=3,
                                   loss_intervals=((2.0, 3.0),), loss_mean_up_time=1.0, loss_mean_down_time=0.4,
                                   odometry_scale_error=0.05, odometry_heading_rate_bias=0.01)
    poses = [(0.02 * k, 0.01 * k, 0.003 * k) for k in range(120)]
    rates = [(0.2, 0.03)] * 120
    first = CameraPositioning(params)
    first.initialize(*poses[0])
    drive(params, poses[:60], rates[:60], start=first)
    saved = json.loads(json.dumps(first.get_state()))
    rest = [first.step((60 + k) * H, *p, *r) for k, (p, r) in enumerate(zip(poses[60:], rates[60:]))]
    second = CameraPositioning(params)
    second.set_state(saved)
    again = [second.step((60 + k) * H, *p, *r) for k, (p, r) in enumerate(zip(poses[60:], rates[60:]))]
    assert again == rest
    assert {o[4] for o in rest} >= {SOURCE_CAMERA, SOURCE_ODOMETRY}


def test_a_state_of_another_latency_is_refused():
    cam = CameraPositioning(PositioningParameters(latency=2))
    cam.initialize(0.0, 0.0, 0.0)
    state = cam.get_state()
    with pytest.raises(ValueError, match="holds 2 frames of .* its latency needs 1"):
        CameraPositioning(PositioningParameters(latency=1)).set_state(state)


# -- link losses and odometry ------------------------------------------------------------------------

def arc(x0, y0, th0, v, w, t):
    """Closed form of x' = v cos th, y' = v sin th, th' = w from (x0, y0, th0) after t."""
    if w == 0.0:
        return x0 + v * t * math.cos(th0), y0 + v * t * math.sin(th0), th0
    return (x0 + v / w * (math.sin(th0 + w * t) - math.sin(th0)),
            y0 - v / w * (math.cos(th0 + w * t) - math.cos(th0)), th0 + w * t)


@pytest.mark.parametrize("omega", [0.0, 0.2])
def test_odometry_follows_the_analytic_arc_with_its_drift(omega):
    v = 0.5
    b_v, b_w = 0.04, 0.01
    n = 100
    poses = [arc(1.0, 2.0, 0.4, v, omega, k * H) for k in range(n)]
    lost_from, lost_to = 30, 80  # steps
    params = PositioningParameters(loss_intervals=((lost_from * H, lost_to * H),),
                                   odometry_scale_error=b_v, odometry_heading_rate_bias=b_w)
    out = drive(params, poses, [(v, omega)] * n)
    start = poses[lost_from - 1]  # the last frame before the loss
    for k in range(lost_from, lost_to):
        expected = arc(*start, (1.0 + b_v) * v, omega + b_w, (k - lost_from + 1) * H)
        assert out[k][:3] == pytest.approx(expected, abs=1e-12)
        assert out[k][3:] == (1, SOURCE_ODOMETRY)
    assert out[lost_to][:3] == poses[lost_to]  # the camera's again with the first frame
    assert out[lost_to][3:] == (1, SOURCE_CAMERA)


def test_an_empty_loss_interval_loses_nothing():
    assert PositioningParameters(loss_intervals=((0.0, 0.0), (2.0, 3.0), (4.0, 4.0))).loss_intervals == ((2.0, 3.0),)


def test_the_estimate_rejoins_the_camera_at_the_next_frame():
    params = PositioningParameters(camera_period=4 * H, loss_intervals=((1.0, 1.5),))  # back at step 15
    poses = line(30)
    out = drive(params, poses, [(0.1, 0.0)] * 30)
    assert [o[4] for o in out[10:17]] == [SOURCE_ODOMETRY] * 6 + [SOURCE_CAMERA]
    assert out[16][:3] == poses[16]


def test_without_fallback_the_last_frame_is_held_and_invalid():
    params = PositioningParameters(loss_intervals=((1.0, 2.0),), odometry_fallback=0)
    poses = line(30)
    out = drive(params, poses, [(0.1, 0.0)] * 30)
    assert all(o[:3] == poses[9] and o[3:] == (0, SOURCE_HOLD) for o in out[10:20])
    assert out[20][:3] == poses[20] and out[20][3:] == (1, SOURCE_CAMERA)


def test_the_random_link_is_seeded_and_down_for_its_share_of_the_time():
    t_up, t_down, n = 3.0, 1.0, 40000
    params = PositioningParameters(loss_mean_up_time=t_up, loss_mean_down_time=t_down, seed=11)
    cam = CameraPositioning(params)
    cam.initialize(0.0, 0.0, 0.0)
    links = []
    for k in range(n):
        cam.step(k * H, 0.0, 0.0, 0.0, 0.0, 0.0)
        links.append(cam.link_up)
    down = 1.0 - sum(links) / n
    assert down == pytest.approx(t_down / (t_up + t_down), abs=0.03)
    # a state lasts ceil(Exp(T)/h) steps: geometric, mean 1 / (1 - e^{-h/T}) steps
    up_runs = [len(list(run)) for up, run in itertools.groupby(links) if up]
    assert sum(up_runs) / len(up_runs) == pytest.approx(1.0 / -math.expm1(-H / t_up), rel=0.1)
    other = CameraPositioning(replace(params, seed=12))
    other.initialize(0.0, 0.0, 0.0)
    other_links = []
    for k in range(2000):
        other.step(k * H, 0.0, 0.0, 0.0, 0.0, 0.0)
        other_links.append(other.link_up)
    assert other_links != links[:2000]


# -- refusals --------------------------------------------------------------------------------------

@pytest.mark.parametrize("change, message", [
    (dict(camera_period=0.15), r"camera_period = 0.15 s is not allowed: it must be a whole multiple of .* h = 0.1 s"),
    (dict(camera_period=0.05), r"camera_period = 0.05 s is not allowed"),
    (dict(latency=-1), r"latency = -1 is not allowed: it must be in 0..1000"),
    (dict(latency=1.5), r"latency = 1.5 is not allowed: it must be an integer"),
    (dict(sigma_position=-0.1), r"sigma_position = -0.1 is not allowed: it must be >= 0"),
    (dict(quantization_heading=math.nan), r"quantization_heading = nan is not allowed: it must be a finite number"),
    (dict(loss_intervals=((0.0, 0.0), (5.0, 4.0))), r"loss2_end = 4 s is not allowed: it must be >= loss2_start = 5 s"),
    (dict(loss_intervals=(3.0,)), r"loss interval 1 = 3.0 is not allowed: it must be \(t_start, t_end\)"),
    (dict(loss_mean_up_time=2.0), r"loss_mean_down_time = 0 s is not allowed with random losses"),
    (dict(odometry_scale_error=-1.0), r"odometry_scale_error = -1 is not allowed: it must be > -1"),
    (dict(odometry_fallback=2), r"odometry_fallback = 2 is not allowed: it must be in 0..1"),
    (dict(seed=-3), r"seed = -3 is not allowed"),
    (dict(h=0.0), r"h = 0 is not allowed: it must be > 0"),
])
def test_bad_parameters_are_refused_by_name(change, message):
    with pytest.raises(ParameterError, match=message):
        PositioningParameters(**change)
