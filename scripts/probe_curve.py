"""Probe (issue 7): a trial's learning curve from Tune's result.json, one row per iteration.

  python scripts/probe_curve.py TRIAL_DIR [--every 2]
Columns: iteration, episodes, env steps, wall s since start, mean episode length and return
of the iteration's episodes, 100-episode mean return, distance, flight fraction, alternating
steps, forward-velocity and joint-acceleration reward terms (episode means), HER relabels.
"""
import argparse
import json
import os


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("trial_dir")
    ap.add_argument("--every", type=int, default=1)
    args = ap.parse_args()
    rows = [json.loads(line) for line in open(os.path.join(args.trial_dir, "result.json"))]
    print("| iter | episodes | env steps | wall s | ep length | ep return | return(100) | distance m "
          "| flight | alt steps | fwd term | joint-acc term | HER relabeled |")
    print("|" + " --- |" * 13)
    wall = 0.0
    for i, d in enumerate(rows):
        t = d["tracked"]
        wall += t["time/iteration_s"]
        if (i + 1) % args.every and i != len(rows) - 1:
            continue
        g = lambda k, f="{:.2f}": f.format(t[k]) if k in t else "-"
        print(f"| {d['training_iteration']} | {t['train/episodes']} | {t['train/env_steps']} | {wall:.0f} "
              f"| {g('train/episode_length_mean', '{:.1f}')} | {g('train/episode_return_iter_mean')} "
              f"| {g('train/episode_return_mean_100')} | {g('env/distance_m', '{:.3f}')} "
              f"| {g('env/flight_fraction', '{:.3f}')} | {g('env/alternating_steps')} "
              f"| {g('reward_term/forward_velocity')} | {g('reward_term/joint_acceleration')} "
              f"| {g('her/relabeled_transitions', '{:.0f}')} |")


if __name__ == "__main__":
    main()
