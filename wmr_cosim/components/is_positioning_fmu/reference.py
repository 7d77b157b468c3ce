"""Reference case of the camera positioning FMU: a robot driving a circle, seen by the default cameras."""

import math

from ...core.positioning import CameraPositioning
from ..reference import ReferenceCase, default_core, sample_time

_OUTPUTS = ("x_m", "y_m", "theta_m", "valid", "source")


def reference_case():
    """60 s of the robot on a circle of radius 2 m at 0.1 m/s (true pose in closed form), default parameters."""
    params = default_core("is_positioning")
    h, n = params.h, 600
    v, radius = 0.1, 2.0
    omega = v / radius

    def pose(k):
        theta = omega * sample_time(k, h)
        return radius * math.sin(theta), radius * (1.0 - math.cos(theta)), theta, v, omega

    camera = CameraPositioning(params)
    camera.initialize(*pose(0))
    in_rows = [(sample_time(k, h),) + pose(k) for k in range(n + 1)]
    out_rows = [(0.0, camera.x, camera.y, camera.theta, float(camera.valid), float(camera.source))]
    for k in range(n):
        x, y, theta, valid, source = camera.step(sample_time(k, h), *pose(k))
        out_rows.append((sample_time(k + 1, h), x, y, theta, float(valid), float(source)))
    return ReferenceCase("wmr_is_positioning", 0.0, sample_time(n, h), h, (("x", "y", "theta", "v", "omega"), in_rows),
                         (_OUTPUTS, out_rows))
