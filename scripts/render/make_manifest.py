#!/usr/bin/env python3
"""Writes scripts/render/manifest.tsv: every render that specden's shipped models trained or
were validated on, beyond the dataset's own train/ folder, one a line (README, "Rendering
training data of our own"). render_missing.sh reads it, renders what is missing into the cache
and fills in the checksums that are still `-`.

Usage: make_manifest.py [--dataset DIR] [-o MANIFEST]
DIR defaults to $SPECDEN_DATASET or ../shared/dataset beside the repository; its textured/ and
caustics/ SHA256SUMS give the checksums of the renders that are already there. Checksums that an
existing MANIFEST holds for the same set, scene and file are kept, so running it again changes
only what the lists below change.
"""
import argparse
import hashlib
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
COLUMNS = ["set", "scene", "file", "source", "generator", "gen_seed", "gen_options", "spp", "seed",
           "renderer", "scene_sha256", "sha256", "pixels_sha1"]
RESERVED = range(9000, 10000)
REF_SPP, REF_SEED, REF_B_SEED, INPUT_SEED = 512, 7777, 8801, 1
OWN_GEN = "scripts/render/gen_textured_scenes.py"
DATASET_GEN = "dataset:gen_scenes.py"
# The dataset's train/ scenes (1000-1039, 2000-2003, 3000-3003) less its validation split
# 1012-1015 and 3002-3003, which our runs held out too (--val-scenes 1012-1015,3002-3003,5000-5001).
DATASET_TRAIN = [i for i in list(range(1000, 1040)) + list(range(2000, 2004)) + list(range(3000, 3004))
                 if not (1012 <= i <= 1015 or i in (3002, 3003))]
REALISATIONS = [(16, 2), (16, 3), (16, 4), (64, 2)]  # spp, seed
# Validation sequences (issue 33): 8 frames of a camera path at 192 pixels, each frame its own
# sampler seeds, as a renderer's animated seed gives (the same seed every frame would make the
# noise stick to the screen). Two references a frame, independent, for noise-corrected flicker;
# 256 spp, as two of them cost one 512-spp reference.
SEQUENCES = [(5100, "--res 192"), (5120, "--res 192 --moving")]  # gen seed (= first frame's id), options
SEQ_FRAMES, SEQ_REF_SPP = 8, 256
SEQ_SEEDS = {"spp0016.exr": (16, 100), "spp0064.exr": (64, 200), "ref.exr": (SEQ_REF_SPP, 7700),
             "ref_b.exr": (SEQ_REF_SPP, 8700)}  # file: spp, seed base (+ frame)
# Training sequences for a recurrent temporal network (issue 33): six camera paths at 256
# pixels, three with a moving object. The target of each frame is an independent 128-spp
# render, not a reference: a squared error stays unbiased on it (Noise2Noise), at a quarter of
# a 512-spp reference's cost.
TRAIN_SEQUENCES = [(5200 + 10 * i, "--moving" if i % 2 else "-") for i in range(6)]
# Spectral validation scenes (issue 34): pbrt-v4's spectral film (16 bands) at 128 pixels, two
# references for noise-corrected band scores, and gbuffer.exr, the gbuffer film's AOVs of the
# same view (render_lib.sh swaps the film). Every third with --caustics: emission lines.
SPECTRAL_VAL = [(5300 + i, "--res 128 --spectral" + (" --caustics" if i % 3 == 2 else "")) for i in range(6)]
TRAIN_SEQ_SEEDS = {"spp0016.exr": (16, 300), "spp0064.exr": (64, 400), "target.exr": (128, 500)}


def renderer():
    with open(os.path.join(HERE, "pbrt-albedo-first-hit.patch"), "rb") as f:
        return "pbrt-v4 5f7a606 + pbrt-albedo-first-hit.patch " + hashlib.sha256(f.read()).hexdigest()[:8]


def rows(dataset):
    r = renderer()

    def row(set_, scene, file, source, gen, gen_seed, gen_opts, spp, seed, sha="-", scene_sha="-"):
        for v in (scene, gen_seed, seed):
            assert not (isinstance(v, int) and v in RESERVED), "reserved id or seed %d" % v
        return dict(zip(COLUMNS, [set_, str(scene), file, source, gen, str(gen_seed), gen_opts, str(spp),
                                  str(seed), r, scene_sha, sha, "-"]))

    def scene_rows(set_, ids, gen, opts, ref_b=False):
        out = []
        for i in ids:
            out += [row(set_, i, "spp0016.exr", "render", gen, i, opts, 16, INPUT_SEED),
                    row(set_, i, "spp0064.exr", "render", gen, i, opts, 64, INPUT_SEED),
                    row(set_, i, "ref.exr", "render", gen, i, opts, REF_SPP, REF_SEED)]
            if ref_b:
                out.append(row(set_, i, "ref_b.exr", "render", gen, i, opts, REF_SPP, REF_B_SEED))
        return out

    def sequence_rows(set_, sequences, seeds=SEQ_SEEDS):
        out = []
        # Every sequence's inputs first, its references last: the inputs are usable early.
        for file, (spp, seed) in seeds.items():
            for first, opts in sequences:
                for k in range(SEQ_FRAMES):
                    frame_opts = (opts + (" --frame %d" % k if k else "")).replace("- ", "").strip() or "-"
                    out.append(row(set_, first + k, file, "render", OWN_GEN, first, frame_opts, spp, seed + 1 + k))
        return out

    def real_rows(scene_from, ids):
        return [row("real", i, "spp%04d_seed%d.exr" % (spp, seed), "render", scene_from, "-", "-", spp, seed)
                for i in ids for spp, seed in REALISATIONS]

    def dataset_rows(folder, ids, opts):
        sums = {}
        with open(os.path.join(dataset, folder, "SHA256SUMS")) as f:
            for line in f:
                sha, path = line.split()
                sums[path.lstrip("./")] = sha
        out = []
        for i in ids:
            scene_sha = sums["scene_%d/scene.pbrt" % i]
            for file, spp, seed in [("spp0016.exr", 16, INPUT_SEED), ("spp0064.exr", 64, INPUT_SEED),
                                    ("ref.exr", REF_SPP, REF_SEED)]:
                out.append(row(folder, i, file, "dataset", OWN_GEN, i, opts, spp, seed,
                               sums["scene_%d/%s" % (i, file)], scene_sha))
        return out

    own_val, own_train = range(5000, 5002), range(5002, 5006)
    textured, coloured, caustics = range(5006, 5016), range(6000, 6010), range(7000, 7010)
    out = []
    out += scene_rows("own_val", own_val, OWN_GEN, "-", ref_b=True)       # held out: validation
    out += scene_rows("own_train", own_train, OWN_GEN, "-")
    out += sequence_rows("seq_val", SEQUENCES)
    for i, opts in SPECTRAL_VAL:
        out += [row("spectral_val", i, "gbuffer.exr", "render", OWN_GEN, i, opts, 16, INPUT_SEED)]
        out += scene_rows("spectral_val", [i], OWN_GEN, opts, ref_b=True)
    out += real_rows("dataset:train", DATASET_TRAIN)
    out += real_rows("scene:own_train", own_train)
    out += real_rows("scene:textured", textured)
    out += scene_rows("coloured", coloured, DATASET_GEN, "-")
    out += real_rows("scene:coloured", coloured)
    out += dataset_rows("textured", textured, "-")
    out += dataset_rows("caustics", caustics, "--caustics")
    out += sequence_rows("seq_train", TRAIN_SEQUENCES, TRAIN_SEQ_SEEDS)
    return out


HEADER = """\
# specden's render manifest: one render a line, tab-separated (written by make_manifest.py; the
# checksums by render_missing.sh, which renders what is missing and checks what is there).
# source render: render_missing.sh makes it, in $SPECDEN_DATA/renders/<set>/scene_<scene>/<file>
#   (SPECDEN_DATA defaults to ~/.cache/specden); the scene comes from the generator:
#   scripts/...py       specden's generator with gen_seed and gen_options (scene_<id>/scene.pbrt)
#   dataset:gen_scenes.py  the dataset's generator, beside it ($SPECDEN_DATASET, default
#                       ../shared/dataset), gen_seed and gen_options (scene_<id>.pbrt, moved)
#   dataset:train       the scene of the dataset's train/scene_<scene>
#   scene:<set>         the scene of that set's scene_<scene> (set real: more noisy
#                       realisations, the layout specden-train --realisations DIR reads)
# source dataset: rendered already, in $SPECDEN_DATASET/<set>/scene_<scene>/<file>; checked only.
# spp and seed are pbrt's --spp and --seed. sha256 is the file's (its header holds the render's
# date and time, so a render of the same bits made elsewhere has another); pixels_sha1 is
# `iinfo --hash` of its pixels, the same for any render of the same build, seed and spp.
# scene_sha256 is the scene file's. `-`: not yet known (filled in by render_missing.sh).
# Not listed: the dataset's own train/ renders. Never any scene or seed 9000-9999 (reserved).
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", default=os.environ.get("SPECDEN_DATASET", os.path.join(REPO, "..", "shared", "dataset")))
    ap.add_argument("-o", "--output", default=os.path.join(HERE, "manifest.tsv"))
    a = ap.parse_args()
    known = {}
    if os.path.exists(a.output):
        with open(a.output) as f:
            lines = [l.rstrip("\n").split("\t") for l in f if not l.startswith("#") and l.strip()]
        head = lines[0]
        for l in lines[1:]:
            d = dict(zip(head, l))
            known[(d["set"], d["scene"], d["file"])] = d
    out = rows(a.dataset)
    for d in out:
        old = known.get((d["set"], d["scene"], d["file"]))
        for c in ("scene_sha256", "sha256", "pixels_sha1"):
            if old and old.get(c, "-") != "-" and d[c] == "-":
                d[c] = old[c]
    with open(a.output + ".tmp", "w") as f:
        f.write(HEADER)
        f.write("\t".join(COLUMNS) + "\n")
        for d in out:
            f.write("\t".join(d[c] for c in COLUMNS) + "\n")
    os.replace(a.output + ".tmp", a.output)
    print("%s: %d renders" % (a.output, len(out)), file=sys.stderr)


if __name__ == "__main__":
    main()
