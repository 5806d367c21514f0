# LVS on youBot from the onboard camera with revisits detected on the encoder's embeddings
# of the observations (lvs.revisit=embed, cosine distance at most 0.003) instead of the
# preset's latent codes; seeds 0-2, otherwise as youbot-onboard-grid (AMD EPYC, 2 cores,
# fp32, one thread per run, beside another run).
dreamer-lvs compare --env youbot --methods lvs --seeds 3 --steps 8000 --jobs 1 --threads 1 \
    --set env.camera=onboard --set lvs.revisit=embed --set lvs.threshold=0.003 --out DIR
dreamer-lvs report DIR
