"""One rule for bad values in the runtime and the behaviours: ``ConfigError`` (a ``ValueError``)
naming ``Owner.field = value`` and the bound (``ers7.validation``)."""

from __future__ import annotations

import math

import pytest

from behaviors.gait_trial import GaitTrialConfig
from ers7.errors import ConfigError
from runtime.motion import HeadPosture, TurnInPlace, Walk
from runtime.motion.scripts import Segment
from runtime.percept_source import Pose2D
from runtime.posture import Keyframe, pose_from_degrees
from runtime.world_model import BallFilterParams, LandmarkTracker

NAN = float("nan")
STAND = (0.0,) * 15

CASES = [
    (lambda: BallFilterParams(lost_after_s=0.0), r"BallFilterParams.lost_after_s = 0.0: must be a finite number > 0"),
    (lambda: BallFilterParams(meas_noise_mm=NAN), r"BallFilterParams.meas_noise_mm = nan: must be a finite number > 0"),
    (lambda: LandmarkTracker(image_half_diagonal_px=-1.0), r"LandmarkTracker.image_half_diagonal_px = -1.0: "),
    (lambda: Pose2D(0.0, math.inf, 0.0), r"Pose2D.y_mm = inf: must be a finite number"),
    (lambda: Pose2D(0.0, 0.0, True), r"Pose2D.heading_rad = True: must be a finite number"),
    (lambda: Keyframe("look", STAND, move_s=-0.1, hold_s=0.0), r"Keyframe\('look'\).move_s = -0.1: must be a finite number >= 0"),
    (lambda: pose_from_degrees("sit", {"lf_knee": "ninety"}), r"pose 'sit'.lf_knee = 'ninety': must be a finite number"),
    (lambda: Segment("over_ball", 0.0, (0.0, 0.0, 0.0)), r"Segment\('over_ball'\).duration_s = 0.0: must be a finite number > 0"),
    (lambda: Walk(speed_fraction=2.0), r"Walk.speed_fraction = 2.0: must be a finite number in \[-1, 1\]"),
    (lambda: TurnInPlace(9.0), r"TurnInPlace.rate_rad_s = 9.0: must be a finite number in \[-6, 6\]"),
    (lambda: HeadPosture(speed_fraction=0.0), r"HeadPosture.speed_fraction = 0.0: must be a finite number in \(0, 1\]"),
    (lambda: GaitTrialConfig(find_turn_rate_rad_s=7.0), r"GaitTrialConfig.find_turn_rate_rad_s = 7.0: "),
]


@pytest.mark.parametrize("make,message", CASES, ids=[m.split(" =")[0].replace("\\", "") for _, m in CASES])
def test_a_bad_value_is_a_config_error_naming_owner_field_and_value(make, message):
    with pytest.raises(ConfigError, match=message):
        make()
