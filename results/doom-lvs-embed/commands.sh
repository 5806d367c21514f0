# LVS on ViZDoom with revisits decided on the encoder's embeddings of the frames
# (lvs.revisit=embed, cosine distance at most 0.01, the world preset's detector since these
# runs) instead of the latent state's total-variation distance at 0.1; world preset
# otherwise, seeds 0-2, 20,000 env steps, then the final evaluation of 100 greedy episodes
# (AMD EPYC, 2 cores, fp32, one thread per run, two runs side by side). Seeds 1-2 ran in one
# call, seed 0 in another beside it.
S="--steps 20000 --jobs 1 --threads 1 --set lvs.revisit=embed --set lvs.threshold=0.01 --out DIR"
dreamer-lvs compare --env doom --methods lvs --first-seed 1 --seeds 2 $S
dreamer-lvs compare --env doom --methods lvs --first-seed 0 --seeds 1 $S
dreamer-lvs report DIR
