#!/usr/bin/env python3
"""Sums fluence_probe's CSV over classes of particles: the path tracer's light against the
column model's, and the path tracer's optical depth toward the sun against the column's.

    cargo run --release -p cumulus-reference --example fluence_probe -- SCENE N PATHS [KEY=VALUE ...] > probe.csv
    python3 scripts/probe-classes.py probe.csv

Each ratio is a ratio of sums over the class (the probe's particles are spread evenly through
the field's list, so a sum weights them alike): `off/model` the off-peak mean radiance at the
centre, `ref/model` the same over the whole sphere, `face/model` the radiance toward the eye at
the side facing it against the model's mean radiance there, `traced/column` the path tracer's
optical depth from the centre toward the sun against `above + own / 2`.
"""
import csv
import sys


def main(path):
    rows = list(csv.DictReader(open(path)))

    def col(name):
        return [float(r[name]) for r in rows]

    height, beam = col("height"), col("beam")
    model, ref, off = col("model"), col("reference"), col("off_peak")
    face, model_face = col("face"), col("model_face")
    above, own, traced = col("above"), col("own"), col("traced_above")
    classes = [
        ("all", lambda i: True),
        ("lowest 200 m", lambda i: height[i] < 200),
        ("lowest 200 m, beam < 0.3", lambda i: height[i] < 200 and beam[i] < 0.3),
        ("lowest 200 m, beam >= 0.3", lambda i: height[i] < 200 and beam[i] >= 0.3),
        ("200-600 m up", lambda i: 200 <= height[i] < 600),
        ("600 m up and higher", lambda i: height[i] >= 600),
    ]
    print("| particles | n | off/model | ref/model | face/model | traced/column |")
    print("|---|---|---|---|---|---|")
    for name, keep in classes:
        idx = [i for i in range(len(rows)) if keep(i)]
        if not idx:
            continue

        def ratio(a, b):
            return sum(a[i] for i in idx) / max(sum(b[i] for i in idx), 1e-30)

        column = [above[i] + 0.5 * own[i] for i in range(len(rows))]
        print(
            f"| {name} | {len(idx)} | {ratio(off, model):.2f} | {ratio(ref, model):.2f} | "
            f"{ratio(face, model_face):.2f} | {ratio(traced, column):.2f} |"
        )


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: probe-classes.py PROBE.csv")
    main(sys.argv[1])
