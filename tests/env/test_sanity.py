"""The scripted gait shows the robot is controllable with the chosen actuator limits."""
from gustwind.sanity import survival


def test_scripted_gait_stands_and_steps_for_a_whole_calm_episode():
    (result,) = survival(0, episodes=1, seed=0, profile="geared")  # the gait is tuned for geared
    assert result["survived_s"] == 10.0 and result["end"] == "time_limit"
    assert result["alternating_steps"] >= 10  # it really steps, foot after foot
    assert result["flight_fraction"] < 0.05  # walking, not hopping
