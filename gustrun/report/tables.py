"""Table 3 and Figure 12's table (Markdown) from loaded runs."""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Optional

import numpy as np

from gustrun.report.runs import (
    METHOD_TITLES, PAPER_TABLE3, TABLE3_WIND_LEVEL, RunData, by_method_level,
    episodes_to_threshold, methods_in_order, running_mean,
)


@dataclass
class Table3Row:
    method: str
    runs: int
    #: the return the method's running mean had to reach (the report's threshold, or with
    #: reward marks its reward's), and that reward
    threshold: float = float("nan")
    reward: str = ""
    reached: list[int] = field(default_factory=list)
    reached_env_steps: list[float] = field(default_factory=list)
    reached_seconds: list[float] = field(default_factory=list)
    #: per seed: best running mean (full windows, else over all episodes), episodes, env
    #: steps and training seconds at the end
    best_mean: list[float] = field(default_factory=list)
    episodes: list[int] = field(default_factory=list)
    env_steps: list[float] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)

    @property
    def mean(self) -> float:
        return float(np.mean(self.reached)) if self.reached else float("nan")

    @property
    def std(self) -> float:
        return float(np.std(self.reached)) if self.reached else float("nan")


def _mean_std(values, fmt="{:.0f}") -> str:
    """'m' for one value, 'm +- s' (mean, std) for several, '-' for none."""
    if not values:
        return "-"
    if len(values) == 1:
        return fmt.format(values[0])
    return f"{fmt.format(np.mean(values))} +- {fmt.format(np.std(values))}"


def figure12_markdown(runs: list[RunData]) -> Optional[str]:
    """Figure 12's numbers per method and tested level, mean +- std over seeds; under
    checkpoint.select: return, the best checkpoint by test beside the kept one."""
    table = _figure12_table(runs, "kept")
    if table is None:
        return None
    lines = [
        "# Figure 12: the best checkpoint's test, by wind level",
        "",
        "Deterministic policy, seeded 10 s episodes; each cell is the mean +- std over seeds of "
        "the per-seed means. Stable walking: `gustrun.evaluate.WALKING` (survives, a foot on "
        "the ground >= 90 % of steps, >= 3 alternating steps, 0.05 m/s < mean speed <= "
        "sqrt(0.5 g L), abs(y) <= 0.5 m).",
        "",
    ] + table
    chosen = _figure12_table(runs, "test")
    if chosen is not None:
        steps = [r.test_chosen_env_steps for r in runs if r.test_chosen_env_steps is not None]
        lines += [
            "",
            "## Beside it: the best checkpoint by test",
            "",
            "The kept checkpoint above is the paper's (best 100-episode return). Each trial also "
            "tested its periodic checkpoints on seeded deterministic episodes and kept the best "
            "by that test (walked share first, then return; `checkpoint.select: test`'s rule): "
            "here it is, tested on the same evaluation seeds as the kept one (taken at "
            f"{_mean_std(steps)} env steps).",
            "",
        ] + chosen
    per_seed = _figure12_per_seed(runs)
    if per_seed is not None:
        lines += [
            "",
            "## Per seed: the share of test episodes that walked",
            "",
            "Each trial's stable-walking share at each tested level: the kept checkpoint, and "
            "after the slash the best by test where the trial has one. Seeds that walk "
            f">= {WALKING_MARK:.0%} at a level: the count below each method.",
            "",
        ] + per_seed
    return "\n".join(lines) + "\n"


def _figure12_per_seed(runs: list[RunData]) -> Optional[list[str]]:
    """Per method and seed, each tested level's walking share of the kept checkpoint (and
    of the best by test), then per method how many seeds walk >= WALKING_MARK per level."""
    levels = sorted({lv for r in runs for chosen in ("kept", "test")
                     for lv, v in r.tested(chosen).items() if v.get("walking_rate") is not None})
    if not levels:
        return None

    def rate(r: RunData, chosen: str, level: int) -> Optional[float]:
        v = r.tested(chosen).get(level, {}).get("walking_rate")
        return float(v) if v is not None and np.isfinite(v) else None

    def cell(r: RunData, level: int) -> str:
        kept, test = rate(r, "kept", level), rate(r, "test", level)
        text = "-" if kept is None else f"{kept:.0%}"
        return text if test is None else f"{text} / {test:.0%}"

    # A grid trained per level (each trial at its own) names the level each trial trained at.
    trained = len({r.wind_level for r in runs}) > 1
    first = "| Method | Trained at | Seed | " if trained else "| Method | Seed | "
    lines = [first + " | ".join(f"level {lv}" for lv in levels) + " |",
             "| --- | " + ("---: | " if trained else "") + "---: | "
             + " | ".join("---:" for _ in levels) + " |"]
    for method in methods_in_order(runs):
        mine = sorted((r for r in runs if r.method == method),
                      key=lambda r: (r.wind_level, r.seed))
        if not any(rate(r, c, lv) is not None for r in mine for c in ("kept", "test")
                   for lv in levels):
            continue
        title = METHOD_TITLES.get(method, method)
        lines += [f"| {title} | " + (f"{r.wind_level} | " if trained else "") + f"{r.seed} | "
                  + " | ".join(cell(r, lv) for lv in levels) + " |" for r in mine]

        def count(level: int) -> str:
            out = []
            for chosen in ("kept", "test"):
                got = [rate(r, chosen, level) for r in mine]
                got = [g for g in got if g is not None]
                if got:
                    out.append(f"{sum(g >= WALKING_MARK - 1e-9 for g in got)}/{len(got)}")
            return " / ".join(out) or "-"

        lines.append(f"| {title}: seeds that walk | " + ("| " if trained else "") + "| "
                     + " | ".join(count(lv) for lv in levels) + " |")
    return lines


def _figure12_table(runs: list[RunData], chosen: str) -> Optional[list[str]]:
    distance = by_method_level(runs, "distance_m_mean", chosen)
    if not distance:
        return None
    other = {name: by_method_level(runs, name, chosen)
             for name in ("survival_rate", "walking_rate", "speed_mps_mean")}
    m, pct = "{:.3f}", "{:.0%}"
    lines = [
        "| Method | Wind level | Seeds | Distance in 10 s (m) | Survival | Stable walking | Speed (m/s) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for method, by_level in distance.items():
        for level in sorted(by_level):
            get = lambda name: other[name].get(method, {}).get(level, [])  # noqa: E731
            lines.append(f"| {METHOD_TITLES.get(method, method)} | {level} | {len(by_level[level])} | "
                         f"{_mean_std(by_level[level], m)} | {_mean_std(get('survival_rate'), pct)} | "
                         f"{_mean_std(get('walking_rate'), pct)} | {_mean_std(get('speed_mps_mean'), m)} |")
    return lines


#: The walking mark of a checkpoint test: issue 13's "at least 8 of 10 episodes".
WALKING_MARK = 0.8
#: A steady trial: at least this share of its checkpoints after the first walk walk too
#: (issue 26 item 2).
STEADY_SHARE = 0.9


def later_walking_share(rates, mark: float = WALKING_MARK) -> Optional[float]:
    """The steadiness of a trial's walk: of the checkpoints tested after the first one that
    walks at a rate >= ``mark``, the share that walk at that rate too; None if no checkpoint
    walks or none was tested after the first that does."""
    rates = np.asarray(rates, dtype=float)
    hits = np.nonzero(rates >= mark - 1e-9)[0]
    if not hits.size or hits[0] + 1 >= rates.size:
        return None
    return float(np.mean(rates[hits[0] + 1:] >= mark - 1e-9))


def checkpoint_tests_markdown(runs: list[RunData], mark: float = WALKING_MARK) -> Optional[str]:
    """When the trials tested their periodic checkpoints (``checkpoint.test_episodes``): per
    seed, the first checkpoint whose test episodes walked at a rate >= ``mark`` (env steps,
    training episodes and seconds then), the share of the later checkpoints that walk too
    (the steadiness measure: :func:`later_walking_share`), the best and the last rate; per
    method, the seeds that got there, the mean +- std of when, and the steadiness. None when
    no trial tested its checkpoints."""
    tested = [r for r in runs if r.test_walking_rate.size]
    if not tested:
        return None
    # checkpoint.test_online_policy: the online policy's tests as a method of their own
    tested += [replace(r, method=f"{r.method} (online policy)",
                       test_walking_rate=r.test_online_walking_rate)
               for r in tested if r.test_online_walking_rate.size]
    lines = [
        "# Checkpoint tests: when the deterministic policy first walks",
        "",
        "Every periodic checkpoint's policy tested on deterministic episodes at the trial's wind "
        "(`checkpoint.test_episodes`, `checkpoint_test/*`); stable walking is "
        f"`gustrun.evaluate.WALKING`. \"First walks\": the first checkpoint at which at least "
        f"{mark:.0%} of the test episodes walked. \"Later walk\": the share of the checkpoints "
        "after it that walk at that rate too (steadiness; - when none came after it). "
        f"\"Steady seeds\": the seeds whose later walk is at least {STEADY_SHARE:.0%}. "
        "\"(online policy)\": where the tested policy is an average of the policy's weights "
        "and `checkpoint.test_online_policy` tested the online one too, at the same checkpoints.",
        "",
        "| Method | Wind level | Seed | Checkpoints tested | First walks: env steps | Episodes | "
        "Training s | Later walk | Best walking rate | Last walking rate |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    summary: dict = {}
    for method in methods_in_order(tested):
        for r in sorted((r for r in tested if r.method == method),
                        key=lambda r: (r.wind_level, r.seed)):
            hits = np.nonzero(r.test_walking_rate >= mark - 1e-9)[0]
            first = ("not yet", "-", "-")
            got = summary.setdefault((method, r.wind_level), {"seeds": 0, "episodes": [],
                                                              "env_steps": [], "seconds": [],
                                                              "later": [], "steady": 0})
            got["seeds"] += 1
            if hits.size:
                episodes = int(r.test_at_episodes[hits[0]])
                steps, secs = r.at_episode(episodes)
                first = (f"{steps:.0f}" if steps is not None else "-", str(episodes),
                         f"{secs:.0f}" if secs is not None and np.isfinite(secs) else "-")
                got["episodes"].append(episodes)
                if steps is not None:
                    got["env_steps"].append(steps)
                if secs is not None and np.isfinite(secs):
                    got["seconds"].append(secs)
            later = later_walking_share(r.test_walking_rate, mark)
            if later is not None:
                got["later"].append(later)
                got["steady"] += later >= STEADY_SHARE - 1e-9
            lines.append(f"| {METHOD_TITLES.get(method, method)} | {r.wind_level} | {r.seed} | "
                         f"{r.test_walking_rate.size} | " + " | ".join(first) +
                         f" | {'-' if later is None else f'{later:.0%}'}"
                         f" | {r.test_walking_rate.max():.0%} | {r.test_walking_rate[-1]:.0%} |")
    lines += [
        "",
        "| Method | Wind level | Seeds that walk | Episodes then | Env steps then | Training s then "
        "| Later walk | Steady seeds |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for (method, level), got in summary.items():
        lines.append(f"| {METHOD_TITLES.get(method, method)} | {level} | "
                     f"{len(got['episodes'])}/{got['seeds']} | {_mean_std(got['episodes'])} | "
                     f"{_mean_std(got['env_steps'])} | {_mean_std(got['seconds'])} | "
                     f"{_mean_std(got['later'], '{:.0%}')} | {got['steady']}/{got['seeds']} |")
    return "\n".join(lines) + "\n"


def checkpoint_levels_markdown(runs: list[RunData]) -> Optional[str]:
    """Where the checkpoint tests ran at several wind levels (a trial trained in every
    wind): per trial, each test's walked and survived episodes at each level. None when no
    trial tested at more than one level."""
    tested = [r for r in runs if r.test_by_level]
    if not tested:
        return None
    lines = [
        "# Checkpoint tests by wind level",
        "",
        "Every periodic checkpoint's deterministic policy tested at each level "
        "(`checkpoint_test/level<L>/`); each cell: episodes that walked (`gustrun.evaluate."
        "WALKING`) / survived / run. A test stopped at `checkpoint.test_stop_below` runs fewer.",
    ]
    lines += _level_steadiness(tested)
    for method in methods_in_order(tested):
        for r in sorted((r for r in tested if r.method == method),
                        key=lambda r: (r.wind_level, r.seed)):
            levels = sorted(r.test_by_level)
            lines += ["", f"## {METHOD_TITLES.get(method, method)}, wind {r.wind_level}, "
                          f"seed {r.seed}", "",
                      "| Env steps | Episodes | " + " | ".join(f"Level {lv}" for lv in levels)
                      + " | All levels walk |",
                      "| ---: | ---: | " + " | ".join("---:" for _ in levels) + " | ---: |"]
            for i, episodes in enumerate(r.test_at_episodes):
                steps, _ = r.at_episode(int(episodes))
                cells, walks = [], True
                for lv in levels:
                    got = r.test_by_level[lv]
                    counted = _walked(got, i)
                    if counted is None:
                        cells.append("-")
                        walks = False
                        continue
                    walked, n = counted
                    cells.append(f"{walked} / {int(round(got['survival_rate'][i] * n))} / {n}")
                    walks = walks and walked >= WALKING_MARK * n - 1e-9
                lines.append(f"| {'-' if steps is None else f'{steps:,.0f}'} | {int(episodes)} | "
                             + " | ".join(cells) + f" | {'yes' if walks else ''} |")
            if r.test_by_cell:
                lines += _direction_table(r)
    return "\n".join(lines) + "\n"


def _level_steadiness(tested: list[RunData]) -> list[str]:
    """Issue 26 item 2's steadiness, level by level: per trial and level, the first test at
    which the level walked at the walking mark and the share of its later tests that did too
    (:func:`later_walking_share`); per method, the seeds that walk each level and the seeds
    that keep it (later walk >= STEADY_SHARE)."""
    lines = ["", "## Steadiness by level", "",
             f"Per trial and level: the env steps of the first test at which at least "
             f"{WALKING_MARK:.0%} of the level's episodes walked, and the share of its later "
             "tests that walked that well too (- when none came after it; not yet: no test "
             f"did). Per method: the seeds that walk the level, and those whose later walk is "
             f"at least {STEADY_SHARE:.0%} (steady).", ""]
    for method in methods_in_order(tested):
        trials = sorted((r for r in tested if r.method == method),
                        key=lambda r: (r.wind_level, r.seed))
        levels = sorted({lv for r in trials for lv in r.test_by_level})
        lines += [f"| {METHOD_TITLES.get(method, method)}: wind, seed | "
                  + " | ".join(f"Level {lv}" for lv in levels) + " |",
                  "| --- | " + " | ".join("---:" for _ in levels) + " |"]
        walked = {lv: 0 for lv in levels}
        steady = {lv: 0 for lv in levels}
        for r in trials:
            cells = []
            for lv in levels:
                got = r.test_by_level.get(lv)
                if got is None:
                    cells.append("-")
                    continue
                ran = np.isfinite(got["episodes"]) & np.isfinite(got["walking_rate"])
                rates = np.asarray(got["walking_rate"], dtype=float)[ran]
                hits = np.nonzero(rates >= WALKING_MARK - 1e-9)[0]
                if not hits.size:
                    cells.append("not yet")
                    continue
                walked[lv] += 1
                steps, _ = r.at_episode(int(r.test_at_episodes[np.nonzero(ran)[0][hits[0]]]))
                later = later_walking_share(rates)
                steady[lv] += later is not None and later >= STEADY_SHARE - 1e-9
                cells.append(f"{'-' if steps is None else f'{steps:,.0f}'}, "
                             f"{'-' if later is None else f'{later:.0%}'}")
            lines.append(f"| {r.wind_level}, {r.seed} | " + " | ".join(cells) + " |")
        lines.append(f"| seeds: walk / steady | "
                     + " | ".join(f"{walked[lv]} / {steady[lv]} of {len(trials)}" for lv in levels)
                     + " |")
        lines.append("")
    return lines[:-1]


def _walked(got: Optional[dict], i: int) -> Optional[tuple[int, int]]:
    """Test i of one level (or level and direction): (episodes that walked, episodes run),
    or None where that test did not run there."""
    n = got["episodes"][i] if got is not None else np.nan
    if not np.isfinite(n):
        return None
    return int(round(got["walking_rate"][i] * n)), int(n)


def _direction_table(r: RunData) -> list[str]:
    """A trial's checkpoint tests by level and direction (checkpoint.test_wind_directions):
    per test and level the episodes that walked in each direction, in one cell."""
    levels = sorted(r.test_by_cell)
    directions = list(next(iter(r.test_by_cell.values())))
    lines = ["", f"Walked of the episodes in each direction ({', '.join(directions)}):", "",
             "| Env steps | " + " | ".join(f"Level {lv}" for lv in levels)
             + " | Every cell walks |",
             "| ---: | " + " | ".join("---:" for _ in levels) + " | ---: |"]
    for i, episodes in enumerate(r.test_at_episodes):
        steps, _ = r.at_episode(int(episodes))
        cells, walks = [], True
        for lv in levels:
            counts = []
            for d in directions:
                counted = _walked(r.test_by_cell[lv].get(d), i)
                if counted is None:
                    counts.append("-")
                    walks = False
                    continue
                walked, n = counted
                counts.append(f"{walked}/{n}")
                walks = walks and walked >= WALKING_MARK * n - 1e-9
            cells.append(" ".join(counts))
        lines.append(f"| {'-' if steps is None else f'{steps:,.0f}'} | " + " | ".join(cells)
                     + f" | {'yes' if walks else ''} |")
    return lines


def wind_draws_markdown(runs: list[RunData]) -> Optional[str]:
    """Where the training episodes drew their wind level: per trial and window of training
    (between checkpoint tests), each level's share of the env steps it trained (from
    ``episode/wind_level``), and under env.wind_adaptive its share of the draws and of its
    recent episodes that fell. None when no trial logged either."""
    drawn = [r for r in runs if len(r.wind_episodes) or r.wind_share]
    if not drawn:
        return None
    lines = [
        "# Training wind by level",
        "",
        "Where each training episode drew its wind level: per window of training (ending at "
        "a checkpoint test) and level, in per cent, **steps** = the level's share of the "
        "window's env steps (`episode/wind_level` x `episode/length`), and with "
        "`env.wind_adaptive` **draws** = its share of the list the episodes drew from and "
        "**falls** = the share of its last 50 episodes that fell (**not walking**, under "
        "`env.wind_adaptive_score: not_walking`: that were not stable walking), both at the "
        "window's end. Under `env.wind_adaptive_score: tests` the draws follow the last "
        "checkpoint test at each level (`checkpoint_levels.md`), and **falls** are still the "
        "training episodes'. With `env.wind_force_adaptive`, **force** = the level's "
        "training force scale at the window's end (100: its full force; the tests blow the "
        "full force).",
    ]
    for method in methods_in_order(drawn):
        for r in sorted((r for r in drawn if r.method == method),
                        key=lambda r: (r.wind_level, r.seed)):
            lines += [""] + _wind_draws_table(r, METHOD_TITLES.get(method, method))
    return "\n".join(lines) + "\n"


def _wind_draws_table(r: RunData, title: str) -> list[str]:
    """One trial's table for wind_draws_markdown."""
    ends = [int(e) for e in r.test_at_episodes]
    if not ends and r.iter_episodes.size:  # no tests: about ten windows
        ends = [int(e) for e in r.iter_episodes[::max(1, r.iter_episodes.size // 10)]]
    if r.iter_episodes.size and (not ends or ends[-1] < r.iter_episodes[-1]):
        ends.append(int(r.iter_episodes[-1]))
    episodes, levels_of, lengths = (r.wind_episodes.T if len(r.wind_episodes)
                                    else (np.zeros(0),) * 3)
    levels = sorted({int(v) for v in levels_of} | set(r.wind_share))
    parts = [name for name, have in (("steps", len(r.wind_episodes)), ("draws", r.wind_share),
                                     (r.wind_score, r.wind_falls), ("force", r.wind_force))
             if have]
    lines = [f"## {title}, wind {r.wind_level}, seed {r.seed} ({' / '.join(parts)}, %)", "",
             "| Env steps | Episodes | " + " | ".join(f"Level {lv}" for lv in levels) + " |",
             "| ---: | ---: | " + " | ".join("---:" for _ in levels) + " |"]
    start = 0
    for end in ends:
        steps, _ = r.at_episode(end)
        i = int(np.searchsorted(r.iter_episodes, end)) if r.iter_episodes.size else 0
        window = (episodes > start) & (episodes <= end)
        total = float(np.nansum(lengths[window]))
        cells = []
        for lv in levels:
            numbers = []
            if "steps" in parts:
                at = window & (levels_of == lv)
                numbers.append(_percent(np.nansum(lengths[at]) / total if total else np.nan))
            for name, per_level in (("draws", r.wind_share), (r.wind_score, r.wind_falls),
                                    ("force", r.wind_force)):
                if name in parts:
                    got = per_level.get(lv)
                    if name == "force" and got is None:
                        numbers.append("100")  # a level not adapted blows its full force
                        continue
                    numbers.append(_percent(got[i] if got is not None and i < got.size
                                            else np.nan))
            cells.append(" / ".join(numbers))
        lines.append(f"| {'-' if steps is None else f'{steps:,.0f}'} | {end} | "
                     + " | ".join(cells) + " |")
        start = end
    return lines


def _percent(share: float) -> str:
    return "-" if not np.isfinite(share) else f"{100 * share:.0f}"


class ReportMarkError(ValueError):
    """A reward mark is missing for a method's reward (the message names both)."""


def table3(runs: list[RunData], threshold: float, window: int,
           wind_level: int = TABLE3_WIND_LEVEL,
           marks: Optional[dict[str, float]] = None) -> list[Table3Row]:
    """Table 3's rows: per method, when its running mean first reached ``threshold``, or
    with ``marks`` ({reward: return}) the mark of the method's reward (a walk-equivalent
    return differs between rewards)."""
    rows = []
    for method in methods_in_order(runs):
        mine = [r for r in runs if r.method == method and r.wind_level == wind_level]
        if not mine:
            continue
        rewards = sorted({r.reward for r in mine})
        if marks is not None:
            missing = [w for w in rewards if w not in marks]
            if missing:
                raise ReportMarkError(
                    f"--reward-marks: no mark for reward {missing[0] or '(not tagged)'!r} "
                    f"of {method}; give one, e.g. {missing[0] or 'standard'}=117")
            if len(rewards) > 1:
                raise ReportMarkError(f"--reward-marks: {method}'s seeds trained on different "
                                      f"rewards {rewards}; report them apart")
        row = Table3Row(method, len(mine), reward=",".join(rewards),
                        threshold=float(marks[rewards[0]] if marks is not None else threshold))
        for r in mine:
            hit = episodes_to_threshold(r.returns, row.threshold, window)
            if hit is not None:
                row.reached.append(hit)
                steps, secs = r.at_episode(hit)
                if steps is not None:
                    row.reached_env_steps.append(steps)
                if secs is not None and np.isfinite(secs):
                    row.reached_seconds.append(secs)
            if r.returns.size:
                mean = running_mean(r.returns, window)
                row.best_mean.append(float(mean[window - 1:].max() if r.returns.size >= window
                                           else mean.max()))
            row.episodes.append(int(r.returns.size))
            if r.iter_env_steps.size:
                row.env_steps.append(float(r.iter_env_steps[-1]))
            if r.iter_seconds.size and np.isfinite(r.iter_seconds[-1]):
                row.seconds.append(float(r.iter_seconds[-1]))
        rows.append(row)
    return rows


def table3_markdown(rows: list[Table3Row], threshold: float, window: int,
                    wind_level: int = TABLE3_WIND_LEVEL,
                    marks: Optional[dict[str, float]] = None) -> str:
    if marks is None:
        lines = [
            f"# Table 3: episodes to first reach reward {threshold:g} at wind level {wind_level}",
            "",
            f"Episode at which the {window}-episode running mean return first reaches {threshold:g} "
            "(full windows only), over seeds. Paper: Zhang et al. 2024, Table 3 (one run per method).",
            "",
            "| Method | Seeds | Reached | Episodes (mean) | Std | Min | Max | Paper | Env steps | Training s |",
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
        ]
    else:
        given = ", ".join(f"{reward} {mark:g}" for reward, mark in sorted(marks.items()))
        lines = [
            f"# Table 3 at each reward's mark, wind level {wind_level}",
            "",
            f"Episode at which the {window}-episode running mean return first reaches the mark "
            f"of the method's reward ({given}: --reward-marks), over seeds (full windows only). "
            "The paper's column is its Table 3, at 135 on its own rewards.",
            "",
            "| Method | Reward | Mark | Seeds | Reached | Episodes (mean) | Std | Min | Max | Paper (135) | Env steps | Training s |",
            "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
        ]
    for row in rows:
        if row.reached:
            stats = (f"{row.mean:.0f}", f"{row.std:.0f}", str(min(row.reached)), str(max(row.reached)))
        else:
            stats = ("not reached", "-", "-", "-")
        paper = PAPER_TABLE3.get(row.method)
        mark = f"{row.reward} | {row.threshold:g} | " if marks is not None else ""
        lines.append(f"| {METHOD_TITLES.get(row.method, row.method)} | {mark}{row.runs} | "
                     f"{len(row.reached)}/{row.runs} | " + " | ".join(stats) +
                     f" | {paper if paper is not None else 'not reached'} | "
                     f"{_mean_std(row.reached_env_steps)} | {_mean_std(row.reached_seconds)} |")
    lines += [
        "",
        "Env steps and training seconds to the threshold are those at the end of the training "
        "iteration in which it was reached (mean +- std over the seeds that reached it).",
        "",
        "## Where each method got to",
        "",
        f"Per seed, then mean +- std over seeds: the best {window}-episode running mean return "
        f"(full windows; over all episodes if fewer), and the budget used.",
        "",
        f"| Method | Seeds | Best return({window}) | Episodes | Env steps | Training s |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in rows:
        lines.append(f"| {METHOD_TITLES.get(row.method, row.method)} | {row.runs} | "
                     f"{_mean_std(row.best_mean, '{:.2f}')} | {_mean_std(row.episodes)} | "
                     f"{_mean_std(row.env_steps)} | {_mean_std(row.seconds)} |")
    return "\n".join(lines) + "\n"
