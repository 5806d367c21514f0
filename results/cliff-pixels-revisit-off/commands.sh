# The command behind this folder, with the presets of this release (--size small is the
# size every run here used). config*.yaml beside it is the resolved config of seed 0;
# report.md, report.json and the figures were written by `dreamer-lvs report` from the run
# folders, and evals.csv holds every greedy evaluation of every run.
dreamer-lvs compare --env cliff --methods lvs --seeds 5 --obs pixels --size small \
    --steps 20000 --jobs 2 --threads 1 --set lvs.revisit=off --out results/cliff-pixels-revisit-off
