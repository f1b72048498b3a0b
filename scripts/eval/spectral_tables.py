#!/usr/bin/env python3
"""The tables of docs/evaluation.md, "Spectral images", from scripts/eval/spectral.sh's
OUTDIR: one specden eval --bands JSON per scene and spp (the noisy input first, then each
design in the order given), and each run's --info log.

Usage: spectral_tables.py OUTDIR DESIGN...
Ratios are each design's truth score over the noisy input's on the same scene, then
averaged over scenes; "worst" is the largest ratio of a scene."""
import glob
import json
import os
import re
import statistics
import sys


def main():
    out, designs = sys.argv[1], sys.argv[2:]
    by_spp = {}
    for path in sorted(glob.glob(os.path.join(out, "*_*.json"))):
        scene, spp = os.path.basename(path)[:-5].split("_")
        by_spp.setdefault(int(spp), []).append((scene, json.load(open(path))))
    for spp, runs in sorted(by_spp.items()):
        print("%d spp, %d scenes (ratios to the noisy input, truth estimated from two references):" % (spp, len(runs)))
        print()
        print("| bands | band MSE (mean / worst) | band relMSE (mean / worst) | spectral angle (mean / worst) | "
              "bands vs own RGB, 8x8 blocks (luminance / rg) | negative | emission line height | spectral stage |")
        print("|---|---|---|---|---|---|---|---|")
        ref_cons = statistics.mean(j["reference"]["consistency_blocks"] for _, j in runs)
        noisy_cons = statistics.mean(j["images"][0]["consistency_blocks"] for _, j in runs)
        ref_chroma = statistics.mean(j["reference"]["chroma_consistency_blocks"] for _, j in runs)
        noisy_chroma = statistics.mean(j["images"][0]["chroma_consistency_blocks"] for _, j in runs)
        for k, name in enumerate(designs):
            mse, rel, ang, cons, chroma, neg, line, secs = [], [], [], [], [], 0, [], []
            for scene, j in runs:
                n, o = j["images"][0], j["images"][k + 1]
                mse.append(o["truth"]["mse"] / n["truth"]["mse"])
                rel.append(o["truth"]["rel_mse"] / n["truth"]["rel_mse"])
                ang.append(o["truth"]["angle_deg"] / n["truth"]["angle_deg"])
                cons.append(o["consistency_blocks"])
                chroma.append(o["chroma_consistency_blocks"])
                neg += o["negative"]
                if "line" in o:
                    line.append(o["line"]["height_ratio"])
                log = open(os.path.join(out, "%s_%04d_%d.log" % (scene, spp, k))).read()
                m = re.search(r"spectral ([0-9.]+) s", log)
                secs.append(float(m.group(1)) if m else 0.0)
            print("| %s | %.3f / %.3f | %.3f / %.3f | %.2f / %.2f | %.1f %% / %.4f | %d | %s | %s |" % (
                name, statistics.mean(mse), max(mse), statistics.mean(rel), max(rel), statistics.mean(ang), max(ang),
                100 * statistics.mean(cons), statistics.mean(chroma), neg,
                "%.2f-%.2f x the reference's (%d scenes)" % (min(line), max(line), len(line)) if line else "-",
                "%.3f s" % statistics.mean(secs) if any(secs) else "-"))
        print()
        print("Bands vs own RGB: the reference's own %.1f %% / %.4f, the noisy input's %.1f %% / %.4f." % (
            100 * ref_cons, ref_chroma, 100 * noisy_cons, noisy_chroma))
        print()
        print("Per scene, %s (ratios as above; bands vs own RGB: this design / the reference):" % designs[min(2, len(designs) - 1)])
        print()
        print("| scene | band MSE | band relMSE | spectral angle (noisy -> out, degrees) | bands vs own RGB |")
        print("|---|---|---|---|---|")
        k = min(2, len(designs) - 1)
        for scene, j in runs:
            n, o = j["images"][0], j["images"][k + 1]
            print("| %s | %.3f | %.3f | %.1f -> %.1f | %.1f %% / %.1f %% |" % (
                scene, o["truth"]["mse"] / n["truth"]["mse"], o["truth"]["rel_mse"] / n["truth"]["rel_mse"],
                n["truth"]["angle_deg"], o["truth"]["angle_deg"], 100 * o["consistency_blocks"],
                100 * j["reference"]["consistency_blocks"]))
        print()


if __name__ == "__main__":
    main()
