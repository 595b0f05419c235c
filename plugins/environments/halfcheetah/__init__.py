"""``halfcheetah``: MuJoCo HalfCheetah-v5, its behaviour policies and their training script."""
