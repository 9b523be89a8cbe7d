"""Exact numbers of the report's running mean and Table 3's episodes-to-threshold."""
import numpy as np

from gustrun.report import RunData, episodes_to_threshold, running_mean, table3, table3_markdown


def test_running_mean_uses_the_last_window_values():
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    assert np.allclose(running_mean(x, 2), [1.0, 1.5, 2.5, 3.5, 4.5])
    assert np.allclose(running_mean(x, 100), [1.0, 1.5, 2.0, 2.5, 3.0])


def test_threshold_counts_full_windows_only():
    returns = np.array([200.0] + [0.0] * 9 + [140.0] * 20)
    # a window of 10 first reaches mean 135 when the last 10 are all 140: episode 20
    assert episodes_to_threshold(returns, 135.0, 10) == 20
    # the lucky first episode alone does not count with a full window
    assert episodes_to_threshold(returns[:10], 135.0, 10) is None
    assert episodes_to_threshold(returns, 135.0, 1) == 1  # raw returns
    assert episodes_to_threshold(returns, 500.0, 10) is None


def test_table3_rows_mean_and_spread_over_seeds():
    def run(method, seed, hit, level=3):
        r = np.zeros(300)
        if hit:
            r[hit - 100:] = 150.0  # the 100-mean first reaches 135 at episode hit - 100 + 90
        return RunData(f"{method}{seed}", method, level, seed, r)

    runs = [run("ddpg-D", 0, 200), run("ddpg-D", 1, 250), run("sac", 0, None),
            run("sac", 1, 220, level=4)]
    rows = table3(runs, 135.0, 100)
    assert [r.method for r in rows] == ["ddpg-D", "sac"]
    assert rows[0].reached == [190, 240] and rows[0].mean == 215 and rows[0].std == 25
    assert rows[1].runs == 1 and rows[1].reached == []
    md = table3_markdown(rows, 135.0, 100)
    assert "| proposed method (D) | 2 | 2/2 | 215 | 25 | 190 | 240 | 2269 |" in md
    assert "| SAC | 1 | 0/1 | not reached |" in md
