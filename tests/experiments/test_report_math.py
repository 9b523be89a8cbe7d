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


def test_figure12_uses_the_tested_levels_and_spreads_over_seeds():
    from gustrun.report import eval_metrics_by_level, figure12_markdown

    metrics = {"eval/distance_m_mean": 0.5, "eval/level3/distance_m_mean": 0.5,
               "eval/level3/survival_rate": 1.0, "eval/level5/distance_m_mean": 0.1,
               "eval/level5/survival_rate": 0.0, "eval/level5/walking_rate": 0.0,
               "eval/levelx/distance_m_mean": 9.0, "loss/critic": 1.0}
    by_level = eval_metrics_by_level(metrics)
    assert by_level == {3: {"distance_m_mean": 0.5, "survival_rate": 1.0},
                        5: {"distance_m_mean": 0.1, "survival_rate": 0.0, "walking_rate": 0.0}}
    empty = np.zeros(3)
    # trained at 3, tested at 3 and 5 (two seeds); a grid trained per level (own level only)
    runs = [RunData("a", "ddpg-D", 3, 0, empty, 0.5, 1.0, by_level),
            RunData("b", "ddpg-D", 3, 1, empty, 0.3, 0.5,
                    {3: {"distance_m_mean": 0.3, "survival_rate": 0.5},
                     5: {"distance_m_mean": 0.3, "survival_rate": 0.2}}),
            RunData("c", "sac", 4, 0, empty, 0.2, 0.9)]
    md = figure12_markdown(runs)
    assert "| proposed method (D) | 3 | 2 | 0.400 +- 0.100 | 75% +- 25% | - | - |" in md
    assert "| proposed method (D) | 5 | 2 | 0.200 +- 0.100 | 10% +- 10% | 0% | - |" in md
    assert "| SAC | 4 | 1 | 0.200 | 90% | - | - |" in md
    assert figure12_markdown([RunData("d", "a3c", 3, 0, empty)]) is None


def test_table3_gives_env_steps_and_seconds_to_threshold_and_where_each_seed_got():
    returns = np.concatenate([np.zeros(100), np.full(100, 150.0)])
    run = RunData("a", "ddpg-D", 3, 0, returns,
                  iter_episodes=np.array([50.0, 150.0, 200.0]),
                  iter_env_steps=np.array([1000.0, 5000.0, 9000.0]),
                  iter_seconds=np.array([10.0, 60.0, 100.0]))
    slow = RunData("b", "ddpg-D", 3, 1, np.zeros(120), iter_episodes=np.array([120.0]),
                   iter_env_steps=np.array([4000.0]), iter_seconds=np.array([40.0]))
    rows = table3([run, slow], 135.0, 10)
    row = rows[0]
    assert row.reached == [109]  # the 10-mean first reaches 135 at episode 109
    assert row.reached_env_steps == [5000.0] and row.reached_seconds == [60.0]  # iteration 2
    assert row.best_mean == [150.0, 0.0] and row.episodes == [200, 120]
    md = table3_markdown(rows, 135.0, 10)
    assert "| 1/2 | 109 | 0 | 109 | 109 | 2269 | 5000 | 60 |" in md
    assert "| proposed method (D) | 2 | 75.00 +- 75.00 | 160 +- 40 | 6500 +- 2500 | 70 +- 30 |" in md


def test_checkpoint_tests_give_when_each_seed_first_walks_8_of_10():
    from gustrun.report import checkpoint_tests_markdown

    iters = dict(iter_episodes=np.array([100.0, 200.0, 300.0]),
                 iter_env_steps=np.array([10000.0, 20000.0, 30000.0]),
                 iter_seconds=np.array([100.0, 200.0, 300.0]))
    walks = RunData("a", "ddpg-D", 3, 0, np.zeros(300), **iters,
                    test_at_episodes=np.array([100.0, 200.0, 300.0]),
                    test_walking_rate=np.array([0.0, 0.8, 0.6]))  # 8/10 counts; 7/10 would not
    never = RunData("b", "ddpg-D", 3, 1, np.zeros(300), **iters,
                    test_at_episodes=np.array([100.0, 200.0, 300.0]),
                    test_walking_rate=np.array([0.0, 0.7, 0.1]))
    untested = RunData("c", "ddpg-B", 3, 0, np.zeros(300), **iters)
    md = checkpoint_tests_markdown([walks, never, untested])
    assert "| proposed method (D) | 3 | 0 | 3 | 20000 | 200 | 200 | 0% | 80% | 60% |" in md
    assert "| proposed method (D) | 3 | 1 | 3 | not yet | - | - | - | 70% | 10% |" in md
    assert "| proposed method (D) | 3 | 1/2 | 200 | 20000 | 200 | 0% | 0/2 |" in md
    steady = RunData("d", "ddpg-D", 3, 2, np.zeros(300), **iters,
                     test_at_episodes=np.array([100.0, 200.0, 300.0]),
                     test_walking_rate=np.array([0.8, 0.9, 1.0]))  # 2 of 2 later walk: steady
    md = checkpoint_tests_markdown([walks, never, steady])
    assert "| proposed method (D) | 3 | 2/3 | 150 +- 50 | 15000 +- 5000 | 150 +- 50 | 50% +- 50% | 1/3 |" in md
    # the online policy's tests of an averaged one (checkpoint.test_online_policy): a row each
    averaged = RunData("e", "ema", 3, 0, np.zeros(300), **iters,
                       test_at_episodes=np.array([100.0, 200.0, 300.0]),
                       test_walking_rate=np.array([0.8, 0.9, 1.0]),
                       test_online_walking_rate=np.array([0.9, 0.0, 1.0]))
    md = checkpoint_tests_markdown([averaged])
    assert "| ema | 3 | 0 | 3 | 10000 | 100 | 100 | 100% | 100% | 100% |" in md
    assert "| ema (online policy) | 3 | 0 | 3 | 10000 | 100 | 100 | 50% | 100% | 100% |" in md
    assert "| ema (online policy) | 3 | 1/1 | 100 | 10000 | 100 | 50% | 0/1 |" in md
    assert "reshaping" not in md  # B tested no checkpoint: not in the table
    assert checkpoint_tests_markdown([untested]) is None


def test_steadiness_is_the_share_of_later_checkpoints_that_walk_too():
    from gustrun.report.tables import later_walking_share

    assert later_walking_share([0.0, 0.8, 1.0, 0.7, 0.9, 0.8]) == 0.75  # 3 of the 4 after
    assert later_walking_share([0.0, 0.5]) is None  # never walked
    assert later_walking_share([0.1, 0.9]) is None  # nothing tested after the first walk
    assert later_walking_share([1.0, 0.0, 0.0]) == 0.0
    assert later_walking_share([0.5, 0.6, 0.5], mark=0.5) == 1.0


def test_figure12_puts_the_test_chosen_checkpoint_beside_the_kept_one():
    from gustrun.report import figure12_markdown
    from gustrun.report.runs import test_chosen_by_level

    metrics = {"eval_test_chosen/distance_m_mean": 4.0, "eval_test_chosen/walking_rate": 1.0,
               "eval_test_chosen/train_env_steps": 90000.0, "eval_test_chosen/train_episodes": 900.0,
               "eval/distance_m_mean": 1.0}
    assert test_chosen_by_level(metrics, 3) == {3: {"distance_m_mean": 4.0, "walking_rate": 1.0}}
    assert test_chosen_by_level({"eval_test_chosen/level5/distance_m_mean": 2.0,
                                 "eval_test_chosen/distance_m_mean": 4.0}, 3) == {
        5: {"distance_m_mean": 2.0}}
    empty = np.zeros(3)
    kept_only = RunData("a", "ddpg-A", 3, 0, empty, 1.0, 0.5)
    assert "best checkpoint by test" not in figure12_markdown([kept_only])
    both = RunData("b", "ddpg-A", 3, 1, empty, 2.0, 1.0,
                   test_chosen_by_level=test_chosen_by_level(metrics, 3),
                   test_chosen_env_steps=90000.0)
    md = figure12_markdown([kept_only, both])
    kept, chosen = md.split("## Beside it: the best checkpoint by test")
    assert "| standard DDPG (A) | 3 | 2 | 1.500 +- 0.500 |" in kept
    assert "| standard DDPG (A) | 3 | 1 | 4.000 | - | 100% | - |" in chosen
    assert "taken at 90000 env steps" in chosen
    # Per seed: the kept one has no walking share here, the best by test walked every episode.
    assert "| standard DDPG (A) | 1 | - / 100% |" in md
    assert "| standard DDPG (A): seeds that walk | | 1/1 |" in md


def test_figure12_counts_the_seeds_that_walk_at_each_level():
    from gustrun.report import figure12_markdown

    empty = np.zeros(3)

    def run(seed, kept3, kept5, test3=None):
        return RunData(f"s{seed}", "ddpg-C", 3, seed, empty, 4.0, 1.0,
                       {3: {"distance_m_mean": 4.0, "walking_rate": kept3},
                        5: {"distance_m_mean": 1.0, "walking_rate": kept5}},
                       test_chosen_by_level=({3: {"distance_m_mean": 4.0, "walking_rate": test3}}
                                             if test3 is not None else {}))

    md = figure12_markdown([run(2, 0.2, 0.8, 0.9), run(0, 1.0, 0.1, 1.0), run(1, 0.8, 0.0)])
    per_seed = md.split("## Per seed")[1]
    rows = [line for line in per_seed.splitlines() if line.startswith("| DDPG")]
    assert rows == [  # seeds in order; 80 % walks, 79 % would not
        "| DDPG + adaptive exploration + HER (C) | 0 | 100% / 100% | 10% |",
        "| DDPG + adaptive exploration + HER (C) | 1 | 80% | 0% |",
        "| DDPG + adaptive exploration + HER (C) | 2 | 20% / 90% | 80% |",
        "| DDPG + adaptive exploration + HER (C): seeds that walk | | 2/3 / 2/2 | 1/3 |"]
    # A grid trained per level names the level each trial trained at.
    other = RunData("t", "ddpg-C", 5, 0, empty, 1.0, 1.0, {5: {"walking_rate": 0.5}})
    md = figure12_markdown([run(0, 1.0, 0.1), other])
    assert "| DDPG + adaptive exploration + HER (C) | 3 | 0 | 100% | 10% |" in md
    assert "| DDPG + adaptive exploration + HER (C) | 5 | 0 | - | 50% |" in md
    assert "| DDPG + adaptive exploration + HER (C): seeds that walk | | | 1/1 | 0/2 |" in md


def test_return_band_is_each_seeds_running_mean_at_the_env_step():
    from gustrun.report import return_band

    def run(seed, returns, steps_per_episode):
        r = RunData(f"s{seed}", "ddpg-D", 3, seed, np.array(returns, dtype=float))
        # one iteration per two episodes
        r.iter_episodes = np.arange(2, len(returns) + 1, 2, dtype=float)
        r.iter_env_steps = r.iter_episodes * steps_per_episode
        return r

    a = run(0, [0.0, 2.0, 4.0, 6.0], 10)  # episodes end at 10, 20, 30, 40 env steps
    b = run(1, [10.0, 10.0], 15)  # at 15, 30; trained 30 env steps
    grid = np.array([5.0, 10.0, 25.0, 30.0, 40.0])
    mean, low, high = return_band([a, b], 2, grid)
    # at 10: a's window mean 0 (one episode), b none yet; at 25: a (0+2)/2 = 1, b 10;
    # at 30: a (2+4)/2 = 3, b 10; at 40 b had not trained that far
    assert np.isnan(mean[0]) and np.isnan(mean[1]) and np.isnan(mean[4])
    assert np.allclose(mean[2:4], [5.5, 6.5]) and np.allclose(low[2:4], [1.0, 3.0])
    assert np.allclose(high[2:4], [10.0, 10.0])
    alone, _, _ = return_band([a], 2, grid)
    assert np.allclose(alone, [np.nan, 0.0, 1.0, 3.0, 5.0], equal_nan=True)
    assert return_band([RunData("x", "sac", 3, 0, np.zeros(0))], 2, grid) is None


def test_table3_at_each_rewards_mark():
    """With reward marks each method's threshold is its reward's: a standard-reward method
    whose mean sits at 120 reaches its 117 and not 135; a reshaped one at 105 reaches 100."""
    import pytest

    from gustrun.report import ReportMarkError

    def run(method, seed, reward, level_return):
        r = np.zeros(300)
        r[100:] = level_return  # the 100-mean passes x when enough of the window is at level_return
        return RunData(f"{method}{seed}", method, 3, seed, r, reward=reward)

    runs = [run("ddpg-A", 0, "standard", 120.0), run("ddpg-A", 1, "standard", 120.0),
            run("ddpg-B", 0, "reshaped", 105.0)]
    marks = {"standard": 117.0, "reshaped": 100.0}
    rows = table3(runs, 135.0, 100, marks=marks)
    assert [(r.method, r.reward, r.threshold) for r in rows] == [
        ("ddpg-A", "standard", 117.0), ("ddpg-B", "reshaped", 100.0)]
    # 100-mean = 120 k / 100 after k episodes at 120: 117 first at k = 98 (episode 198)
    assert rows[0].reached == [198, 198]
    assert rows[1].reached == [196]  # 105 k / 100 >= 100 at k = 96
    assert table3(runs, 135.0, 100)[0].reached == []  # at 135 neither seed gets there
    md = table3_markdown(rows, 135.0, 100, marks=marks)
    assert "at each reward's mark" in md and "reshaped 100, standard 117" in md
    assert "| standard DDPG (A) | standard | 117 | 2 | 2/2 | 198 | 0 | 198 | 198 | 2578 |" in md, md
    assert "| DDPG + reward reshaping (B) | reshaped | 100 | 1 | 1/1 | 196 |" in md, md
    with pytest.raises(ReportMarkError, match="no mark for reward 'reshaped' of ddpg-B"):
        table3(runs, 135.0, 100, marks={"standard": 117.0})


def test_checkpoint_levels_give_each_tests_walks_and_survivals_at_each_level():
    from gustrun.report import checkpoint_levels_markdown

    iters = dict(iter_episodes=np.array([100.0, 200.0]),
                 iter_env_steps=np.array([10240.0, 20480.0]),
                 iter_seconds=np.array([100.0, 200.0]))
    by_level = {0: {"walking_rate": np.array([2 / 3, 1.0]), "survival_rate": np.array([1.0, 1.0]),
                    "episodes": np.array([3.0, 3.0])},
                5: {"walking_rate": np.array([0.0, 1.0]), "survival_rate": np.array([0.5, 1.0]),
                    "episodes": np.array([2.0, 3.0])}}
    every = RunData("a", "crossq", 3, 1, np.zeros(200), **iters,
                    test_at_episodes=np.array([100.0, 200.0]),
                    test_walking_rate=np.array([0.5, 5 / 6]), test_by_level=by_level)
    one_level = RunData("b", "crossq", 3, 0, np.zeros(200), **iters,
                        test_at_episodes=np.array([100.0]), test_walking_rate=np.array([1.0]))
    md = checkpoint_levels_markdown([one_level, every])
    assert "seed 1" in md and "seed 0" not in md
    assert "| Env steps | Episodes | Level 0 | Level 5 | All levels walk |" in md
    assert "| 10,240 | 100 | 2 / 3 / 3 | 0 / 1 / 2 |  |" in md  # 2 of 3 is under 80 %
    assert "| 20,480 | 200 | 3 / 3 / 3 | 3 / 3 / 3 | yes |" in md
    assert checkpoint_levels_markdown([one_level]) is None


def test_checkpoint_levels_give_each_levels_steadiness_per_seed_and_method():
    """Issue 26 item 2's steadiness figure, level by level: the first test that walks a level
    (>= 80 % of its episodes) and the share of the later tests that do too; a test that did
    not run at a level (NaN) counts neither way; per method, seeds that walk and keep it."""
    from gustrun.report import checkpoint_levels_markdown

    n = 5
    iters = dict(iter_episodes=np.arange(1.0, n + 1) * 100,
                 iter_env_steps=np.arange(1.0, n + 1) * 10240,
                 iter_seconds=np.arange(1.0, n + 1) * 100)

    def level(rates):
        rates = np.asarray(rates, dtype=float)
        return {"walking_rate": rates, "survival_rate": np.ones(n),
                "episodes": np.where(np.isfinite(rates), 4.0, np.nan)}

    def trial(seed, by_level):
        return RunData(f"t{seed}", "crossq", 3, seed, np.zeros(500), **iters,
                       test_at_episodes=np.arange(1.0, n + 1) * 100,
                       test_walking_rate=np.zeros(n), test_by_level=by_level)

    # seed 0: level 0 walks from the 2nd test and keeps it; level 5 walks at the 3rd test,
    # not at the 5th, and the 4th did not run there
    steady = trial(0, {0: level([0.5, 1.0, 1.0, 1.0, 1.0]),
                       5: level([0.0, 0.0, 1.0, np.nan, 0.75])})
    # seed 1: level 0 walks first at the 1st test, then 1 of 4 later tests; level 5 never
    lost = trial(1, {0: level([1.0, 0.75, 0.0, 0.5, 1.0]), 5: level([0.0] * n)})
    md = checkpoint_levels_markdown([lost, steady])
    assert "## Steadiness by level" in md
    assert "| crossq: wind, seed | Level 0 | Level 5 |" in md, md
    assert "| 3, 0 | 20,480, 100% | 30,720, 0% |" in md, md
    assert "| 3, 1 | 10,240, 25% | not yet |" in md, md
    assert "| seeds: walk / steady | 2 / 1 of 2 | 1 / 0 of 2 |" in md, md


def test_trials_of_one_method_with_other_settings_are_labelled_as_variants():
    """A probe's --set (or another store's run) makes a method of its own, named by the
    settings that differ; seeds, budgets and an older code version's missing records do not;
    an override only some trials set is 'unset' in the others."""
    from gustrun.report.runs import label_variants

    def trial(method, seed, **spec):
        base = {"spec.seed": str(seed), "spec.trial": f"t{seed}", "spec.budget.env_steps": "300000",
                "spec.env.wind_adaptive_floor": "0.1"}
        base.update({f"spec.{k.replace('__', '.')}": v for k, v in spec.items()})
        return RunData(f"{method}{seed}{sorted(spec)}", method, 3, seed, np.zeros(1), spec=base)

    same = [trial("ddpg-D", 0), trial("ddpg-D", 1, budget__env_steps="500000"),
            trial("ddpg-D", 2, env__future_field="3")]  # a record no default explains
    del same[0].spec["spec.env.wind_adaptive_floor"]  # older code: ran at the default, 0.1
    assert [r.method for r in label_variants(same)] == ["ddpg-D"] * 3
    older = trial("crossq", 0)
    del older.spec["spec.env.wind_adaptive_floor"]
    assert [r.method for r in label_variants([older, trial("crossq", 1, env__wind_adaptive_floor="0.5")])] == [
        "crossq [env.wind_adaptive_floor=0.1]", "crossq [env.wind_adaptive_floor=0.5]"]

    runs = [trial("crossq", 1), trial("crossq", 1, env__wind_adaptive_floor="0.5"),
            trial("crossq", 1, env__wind_adaptive_floor="0.5", env__settings__rs_feet_air_time="10"),
            trial("sac", 0)]
    assert [r.method for r in label_variants(runs)] == [
        "crossq [env.settings.rs_feet_air_time=unset, env.wind_adaptive_floor=0.1]",  # the defaults
        "crossq [env.wind_adaptive_floor=0.5]",
        "crossq [env.settings.rs_feet_air_time=10, env.wind_adaptive_floor=0.5]",
        "sac"]
    # a setting whose default is None reads "none"; each trial names what it moved
    runs = [trial("crossq", 1, env__settings_curriculum="null"),
            trial("crossq", 1, env__settings_curriculum="[[0, {}]]"),
            trial("crossq", 1, env__settings_curriculum="null", env__settings__rs_feet_air_time="10")]
    assert [r.method for r in label_variants(runs)] == [
        "crossq [env.settings.rs_feet_air_time=unset, env.settings_curriculum=none]",
        "crossq [env.settings_curriculum=[[0, {}]]]",
        "crossq [env.settings.rs_feet_air_time=10]"]
    # an optional group recorded field by field: one part of the name, none without it
    force = {"env__wind_force_adaptive__levels": "[5, 6]", "env__wind_force_adaptive__start": "0.5",
             "env__wind_force_adaptive__step": "0.05"}
    runs = [trial("crossq", 1), trial("crossq", 1, env__wind_force_adaptive="null"),
            trial("crossq", 1, **force),
            trial("crossq", 1, **{**force, "env__wind_force_adaptive__start": "0.25"})]
    assert [r.method for r in label_variants(runs)] == [
        "crossq [env.wind_force_adaptive=none]", "crossq [env.wind_force_adaptive=none]",
        "crossq [env.wind_force_adaptive={levels: [5, 6], start: 0.5, step: 0.05}]",
        "crossq [env.wind_force_adaptive={levels: [5, 6], start: 0.25, step: 0.05}]"]


def test_a_variants_figure_files_have_safe_names():
    from gustrun.report.plots import file_safe

    assert file_safe("ddpg-D") == "ddpg-D"
    assert file_safe("crossq [env.wind_adaptive_floor=0.5]") == "crossq_env.wind_adaptive_floor=0.5"
    assert (file_safe("crossq [algorithm_settings.critic_hiddens=[256, 256], env.settings.x=10]")
            == "crossq_algorithm_settings.critic_hiddens=256_256_env.settings.x=10")
    assert file_safe("a/b c") == "a-b_c"
