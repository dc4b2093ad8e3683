# gp-rrt with the three path levers of docs/paths.md, none of them the paper's:
# sub-goals by cost to go, scans between maps for the point memory, and unseen ground that
# joins a drop kept at the drop's distance. Shorter paths on env B's T4 and on the held-out
# crossings; one robot in 78 bench_pits trials still drove into a pit its first scan hid
# (docs/paths.md), which is why these are not the defaults.
#   gpnav trial --task T4 --n 30 --config examples/short-paths.yaml
planner: {subgoal_rule: cost_to_go}
preprocess: {unseen_reach: true}
trial: {memory_scan_distance_m: 0.5}
