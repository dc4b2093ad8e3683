# The paper's Table I (Sec. IV): every method on the same seeds, ground truth and noisy
# localisation (the paper's ALOAM rows), at the paper's trial counts (T2's is not given: it
# runs T1's 10). Run it and report it:
#
#   gpnav sweep table1 --workers 2                  # reports/sweep-table1/, resumes
#   gpnav report reports/sweep-table1 --out reports/table1
#
# A copy of this file (gpnav sweep my-table.yaml) can change the counts, the methods (an
# installed method's name too: docs/methods.md) or add blocks.
methods: [gp-rrt, grid-rrt, putn-like, oracle]
seed: 0                              # trial i of a row runs seed i
blocks:
  - tasks: [T1]                      # env A
    localization: [gt, noisy]
    n: 10
  - tasks: [T2]                      # env B
    localization: [noisy, gt]        # noisy is the paper's row, gt gpnav's target
    n: 10
  - tasks: [T3, T4]                  # env B
    localization: gt
    n: 30
  # The real Environment A mesh (PUTN's mountain scene, BSD-3-Clause), with T1's start and goal.
  # It lives outside this repository (../shared/data/env_a beside a checkout; the path is
  # relative to this file); without it this block is skipped.
  - name: envA-mesh
    terrain: ../../../shared/data/env_a
    apron: 6
    preset: A
    start: [-8, 8]
    goal: [0, -4]
    localization: gt
    n: 10
