"""Writes examples/features-29.csv: 29 synthetic 16-d feature vectors in four families of
unequal size (4, 6, 9, 10, the sizes of the paper's vanilla-clustering table), so that
`gsl partition` has something to work on before the faucet suite and the encoder exist.
These are NOT faucet features; they only have the shape of the paper's input (29 selected
variations). Standard library only: python3 scripts/make_example_features.py"""
import math
import random

rng = random.Random(29)
dims = 16
families = {"two-knob": 4, "lever-on-spout": 6, "wall-mounted": 9, "curved-spout": 10}
centres = {f: [rng.gauss(0, 1) for _ in range(dims)] for f in families}
rows = []
i = 0
for fam, count in families.items():
    for _ in range(count):
        v = [max(0.0, c + rng.gauss(0, 0.35)) for c in centres[fam]]  # ReLU-like, as PointNet++
        rows.append((f"faucet-{i:04d}", fam, v))
        i += 1
rng.shuffle(rows)
with open("examples/features-29.csv", "w") as f:
    f.write("id," + ",".join(f"f{j}" for j in range(dims)) + "\n")
    for id_, _, v in rows:
        f.write(id_ + "," + ",".join(f"{x:.6f}" for x in v) + "\n")
with open("examples/features-29.families.csv", "w") as f:
    f.write("id,family\n")
    for id_, fam, _ in sorted(rows):
        f.write(f"{id_},{fam}\n")
