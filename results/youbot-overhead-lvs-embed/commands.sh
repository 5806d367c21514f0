# LVS on youBot from the default overhead camera with the world preset but revisits on the
# encoder's embeddings (lvs.revisit=embed, cosine distance 0.001; the preset detects with the
# latent code, results/youbot-overhead-lvs-code), 32 x 32 pixels plus the cells-covered
# channel, gamma = 1, seeds 0-1, 16,000 env steps, then a final evaluation of 100 greedy
# episodes; two runs side by side, one thread each, each into its own DIR, then merged
# (AMD EPYC with AVX2, no AVX-512, 2 cores, fp32).
for s in 0 1; do
  dreamer-lvs compare --env youbot --methods lvs --first-seed $s --seeds 1 --steps 16000 --jobs 1 \
      --threads 1 --set lvs.revisit=embed --set lvs.threshold=0.001 --out DIR &
done; wait
dreamer-lvs report DIR
