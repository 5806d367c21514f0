# The commands behind this folder, with the presets of this release (--size small is the
# size every run here used); both were stopped at 36,000 env steps. config-*.yaml are their
# resolved configs; report.md, report.json, curves.png and evals.csv were written from their
# evaluations.
G="dreamer-lvs compare --env gathering --methods lvs --seeds 1 --obs pixels --size small --steps 40000 --jobs 1 --threads 1 --set lvs.tie=0"
$G --set train.recent=0 --out uniform    # uniform replay (DreamerV3 2023)
$G --out recent                          # the Gathering preset: half of each batch from the newest 2,000 steps
