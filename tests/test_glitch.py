"""One communication step of absurd feedback (every state input zero, or the
position 10 m off) does not derail the loop: the controller answers it with a
single bounded command (traction, sprocket-speed and twist limits, the
bounded approach angle, the slip law inverted at a filtered track speed), so
the vehicle is back within 5 cm of the undisturbed run 0.5 s after the glitch
(one seed here; over 20 seeds and both masters `tracked-fmus study glitch`
measures at most 0.09 cm on the paper's turn, with and without the
estimator, and 0.04 cm tramming). The glitch is the study's own hook."""

import copy

import numpy as np
import pytest

from tracked_fmus import scenarios as S
from tracked_fmus.jobs.glitch_study import GLITCH_AT, glitch

LOOPS = ["B_engineered_real_plant", "C_tramming_circle", "D_estimated_paper_noisy"]


@pytest.fixture(scope="module")
def undisturbed(plant_fmu):
    runs = {}

    def run(name):
        if name not in runs:
            runs[name] = S.simulate(plant_fmu.parent, copy.deepcopy(S.SCENARIOS[name]))
        return runs[name]
    return run


@pytest.mark.parametrize("loop", LOOPS)
@pytest.mark.parametrize("kind", ["zero", "jump"])
def test_one_absurd_feedback_step_is_forgotten_within_half_a_second(plant_fmu, undisturbed, loop, kind):
    base = undisturbed(loop)
    data = S.simulate(plant_fmu.parent, copy.deepcopy(S.SCENARIOS[loop]), before_step=glitch(kind))
    assert data["failure"] is None
    np.testing.assert_array_equal(data["time"], base["time"])
    t = data["time"]
    deviation = np.hypot(data["plant.x"] - base["plant.x"], data["plant.y"] - base["plant.y"])
    assert np.all(deviation[t < GLITCH_AT] == 0.0), "nothing changes before the glitch"
    assert deviation.max() > 0.0, "the glitch reached the plant"
    after = t >= GLITCH_AT + 0.5 - 1e-9
    assert deviation[after].max() < 0.05, f"{deviation[after].max():.4f} m off the undisturbed run"
