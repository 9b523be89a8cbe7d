# Issue 26 item 3 by distillation: one student for every wind cell of the goal (levels 0-6 x
# to_left, to_right, head, tail), taught in each cell by the committed policy that walks it
# best (measured with scripts/probe_teachers.py, 10 episodes a cell from seed 40000; the
# every-wind policy's own figures are its goal check's, docs/results/robustness/README.md):
#   - levels 0-3 everywhere, level 4 to_left and tail, level 5 tail: the best every-wind
#     policy (10/10 in each of them);
#   - level 4 to_right: its mirror image (10/10, where it walks 8/10 itself);
#   - levels 5-6 to_left: the level-6 curriculum policy (10/10 and 10/10); to_right: its
#     mirror image (10/10 and 10/10);
#   - head-on at levels 4-6: the head-wind specialist (8/10 at 4, 10/10 at 5; at 6 it
#     stands, 7/10 survive, and no policy walks there);
#   - level 6 tail: the earlier every-wind policy (5/10 in the check whose directions wandered
#     0.3 rad; in fixed directions the best one walks 9/10 there, measured after this file).
# The cells are played in the four fixed directions (no wander), where the teachers were
# measured: with the every-wind policy's own wander (wind_direction_sigma_rad 0.3, which its
# goal check used) the specialists walk few of their cells (docs/distill.md).
# Time: about 20-40 min on one core.
#   .venv/bin/gustwind distill experiments/distill/every_wind.yaml --out runs/distilled.pt
#   .venv/bin/gustwind evaluate runs/distilled.pt --robustness --wind-level 0 1 2 3 4 5 6 \
#       --directions to_left to_right head tail --episodes 10 --seed 40000 --workers 2
name: every_wind_distilled
env:
  settings: {profile: mathworks}
teachers:
  - policy: docs/results/policies/crossq_every_wind_force_curriculum_seed0_276k.pt
    levels: [0, 1, 2, 3]
    directions: [to_left, to_right, head, tail]
  - policy: docs/results/policies/crossq_every_wind_force_curriculum_seed0_276k.pt
    levels: [4]
    directions: [to_left, tail]
  - policy: docs/results/policies/crossq_every_wind_force_curriculum_seed0_276k.pt
    levels: [5]
    directions: [tail]
  - policy: docs/results/policies/crossq_every_wind_force_curriculum_seed0_276k.pt
    mirror: true
    levels: [4]
    directions: [to_right]
  - policy: docs/results/policies/d_td3_curriculum_level6_seed0_200k.pt
    levels: [5, 6]
    directions: [to_left]
  - policy: docs/results/policies/d_td3_curriculum_level6_seed0_200k.pt
    mirror: true
    levels: [5, 6]
    directions: [to_right]
  - policy: docs/results/policies/crossq_head_wind_from_walker_seed0_61k.pt
    levels: [4, 5, 6]
    directions: [head]
  - policy: docs/results/policies/crossq_every_wind_adaptive_tests_seed0_266k.pt
    levels: [6]
    directions: [tail]
student: {hiddens: [512, 512]}
dagger: {iterations: 8, episodes: 3, workers: 1}
