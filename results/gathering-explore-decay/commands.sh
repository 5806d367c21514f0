# The command behind this folder, with the presets of this release (--size small is the
# size every run here used). config*.yaml beside it is the resolved config of seed 0;
# report.md, report.json and the figures were written by `dreamer-lvs report` from the run
# folders, and evals.csv holds every greedy evaluation of every run.
dreamer-lvs compare --env gathering --methods lvs --seeds 1 --obs pixels --size small \
    --steps 20000 --jobs 1 --threads 1 --set train.recent=0 --set lvs.tie=0 \
    --set lvs.explore_final=0.05 --set lvs.explore_steps=10000 --out results/gathering-explore-decay
