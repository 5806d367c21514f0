# Detector settings scored on the final checkpoints of the LVS runs of results/doom-presets-grid
# (seeds 0-2, 20,000 steps) and results/youbot-onboard-grid (seeds 0-2, 8,000 steps), from
# their compare output folders DOOM and YOUBOT, and on the final checkpoint of
# results/youbot-overhead-lvs-code (folder OVERHEAD) (AMD EPYC, 2 cores, one thread).
for s in 0 1 2; do
  python scripts/revisit_detector.py DOOM/doom/lvs/gamma1/seed$s --sampled 10 --greedy 5
  python scripts/revisit_detector.py YOUBOT/youbot/lvs/gamma1/seed$s --sampled 10 --greedy 5
done
python scripts/revisit_detector.py OVERHEAD/youbot/lvs/gamma1/seed0 --sampled 10 --greedy 5
