#!/usr/bin/env bash
# Regenerates docs/results.md from the shipped models: one `specden eval` run (fp32, per
# scene) over the held-out scenes, averaged per image into the page's tables, and the grid
# crop of tests/data. Every figure on the page comes from this run.
#   scripts/make_results.sh [OUTPUT.md]            (default: stdout)
# Environment:
#   DATA     the pbrt-v4 dataset folder (default: ../shared/dataset/train beside the repository)
#   OWN      our own held-out renders 5000-5001, with ref_b.exr (default: own_val/ beside
#            DATA, else ${SPECDEN_DATA:-$HOME/.cache/specden}/renders/own_val); when it is missing the
#            eight-scene table is left out with a note
#   SPECDEN  the specden binary (default: build/plugin/specden)
# The models are the repository's own (SPECDEN_MODELS=models unless set), so an installed
# older set cannot stand in for them.
set -euo pipefail
here=$PWD
repo=$(cd "$(dirname "$0")/.." && pwd)
abs() { case $1 in /*) printf '%s\n' "$1" ;; *) printf '%s\n' "$here/$1" ;; esac; }
data=$(abs "${DATA:-$repo/../shared/dataset/train}")
own_default=$(dirname "$data")/own_val
[ -d "$own_default" ] || own_default=${SPECDEN_DATA:-$HOME/.cache/specden}/renders/own_val
own=$(abs "${OWN:-$own_default}")
specden=$(abs "${SPECDEN:-$repo/build/plugin/specden}")
output=${1:+$(abs "$1")}
export SPECDEN_MODELS=${SPECDEN_MODELS:-$repo/models}
cd "$repo"

[ -x "$specden" ] || { echo "make_results.sh: $specden: no such program (build it, or set SPECDEN)" >&2; exit 1; }
[ -d "$data" ] || { echo "make_results.sh: $data: no such folder (set DATA to the dataset)" >&2; exit 1; }
scenes=1012-1015,3002-3003
datasets=(--dataset "$data")
if [ -d "$own" ]; then
  scenes=$scenes,5000-5001
  datasets+=(--dataset "$own")
else
  echo "make_results.sh: $own: no such folder; the eight-scene table is left out" >&2
fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$specden" eval "${datasets[@]}" --scenes "$scenes" --precision fp32 --per-scene --format csv \
  -o "$tmp/scenes.csv" > /dev/null
"$specden" eval tests/data/texture64_spp0016.exr --ref tests/data/texture64_ref.exr --precision fp32 \
  --format csv -o "$tmp/grid.csv" > /dev/null

python3 - "$tmp/scenes.csv" "$tmp/grid.csv" "$( [ -d "$own" ] && echo 1 || echo 0 )" > "$tmp/results.md" <<'PY'
import csv, re, sys

scenes_csv, grid_csv, have_own = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
VALIDATION = ["scene_1012", "scene_1013", "scene_1014", "scene_1015"]
SIX = VALIDATION + ["scene_3002", "scene_3003"]
EIGHT = SIX + ["scene_5000", "scene_5001"]
# The paper's Table 1 (512-2048 spp renders, Intel Open Image Denoise as the secondary denoiser).
PAPER = {"SRd": ("1029.2", "22.78", "0.798"), "MC": ("921.6", "23.26", "0.827"),
         "merged": ("(c)", "", ""), "GT.color + SRd.L": ("1002.7", "22.89", "0.799"),
         "GT.color + MC.L": ("867.8", "23.52", "0.828"), "GT.L + SRd.color": ("30.2", "38.10", "0.999"),
         "GT.L + MC.color": ("62.5", "34.95", "0.999"), "SRd.color + MC.L": ("900.7", "23.36", "0.827")}
NAMES = {"MC": "MC (Intel in the paper)", "merged": "merged (`mode=merged`)",
         "all-in-one": "**all-in-one** (default, `mode=single`)",
         "fast preview": "fast preview (`mode=fast`, one pass)"}
REDUCED = re.compile(r"^all-in-one, colour")

# images[(scene, spp)] = {output: row}, in eval's row order
images, order = {}, []
for r in csv.DictReader(open(scenes_csv)):
    scene, spp = re.match(r"(.*), (\d+) spp$", r["group"]).groups()
    images.setdefault((scene, int(spp)), {})[r["output"]] = r
    if r["output"] not in order:
        order.append(r["output"])
spps = sorted({spp for _, spp in images})
found = sorted({scene for scene, _ in images})

def f(x):
    return float(x) if x not in ("", None) else None

def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None

def agg(scene_set, spp):
    """Per-image means of every row over the scenes of scene_set at spp, as eval's tables are."""
    imgs = [images[k] for k in sorted(images) if k[1] == spp and k[0] in scene_set]
    out = {}
    for name in order:
        rows = [i[name] for i in imgs]
        truth = [r for r in rows if int(r["truth_images"] or 0) > 0]
        m = {k: mean(f(r[k]) for r in rows) for k in
             ("mse", "psnr", "ssim", "chroma_mse", "colour_shift", "detail_energy", "detail_corr")}
        m["section"] = rows[0]["section"]
        m["truth"] = None
        if truth:
            t = {k: mean(f(r["truth_" + k]) for r in truth) for k in
                 ("mse", "psnr", "chroma_mse", "colour_shift", "detail_energy", "detail_corr")}
            # The reference-noise share, 1 - corrected / raw, of the images that have a second reference.
            for k in ("mse", "colour_shift"):
                raw = mean(f(r[k]) for r in truth)
                t["noise_" + k] = 1 - t[k] / raw if raw else 0
            m["truth"] = t
        out[name] = m
    return out, len(imgs)

def n(x, d):
    return "" if x is None else ("inf" if x == float("inf") else f"{x:.{d}f}")

def detail(m):
    return f"{n(m['detail_energy'], 2)} / {n(m['detail_corr'], 2)}"

def names(rows_wanted):
    return [o for o in order if rows_wanted(o)]

def raw_table(scene_set, rows_wanted, paper):
    groups = [agg(scene_set, s) for s in spps]
    head = "| | output |"
    for s in spps:
        head += f" MSE {s} spp | PSNR | SSIM | C MSE | detail |"
    if paper:
        head += " paper MSE | paper PSNR | paper SSIM |"
    cols = head.count("|") - 1
    lines = [head, "|" + "---|" * cols]
    for o in names(rows_wanted):
        line = f"| {groups[0][0][o]['section']} | {NAMES.get(o, o)} |"
        for g, _ in groups:
            m = g[o]
            line += f" {n(m['mse'], 1)} | {n(m['psnr'], 2)} | {n(m['ssim'], 3)} | {n(m['chroma_mse'], 1)} | {detail(m)} |"
        if paper:
            line += " " + " | ".join(PAPER.get(o, ("", "", ""))) + " |"
        lines.append(line)
    return "\n".join(lines), [k for _, k in groups]

def truth_table(scene_set):
    groups = [agg(scene_set, s) for s in spps]
    head = "| | output |"
    for s in spps:
        head += f" MSE {s} spp | PSNR | C MSE | colour shift | shift / input | detail | ref. noise |"
    cols = head.count("|") - 1
    lines = [head, "|" + "---|" * cols]
    # The merge built as a swap (c) is the merged row again.
    for o in names(lambda o: groups[0][0][o]["truth"] is not None and groups[0][0][o]["section"] != "c"):
        line = f"| {groups[0][0][o]['section']} | {'**all-in-one** (default)' if o == 'all-in-one' else o} |"
        for g, _ in groups:
            t, base = g[o]["truth"], g["noisy input"]["truth"]
            ratio = t["colour_shift"] / base["colour_shift"] if base["colour_shift"] > 0 else None
            line += (f" {n(t['mse'], 1)} | {n(t['psnr'], 2)} | {n(t['chroma_mse'], 2)} | {n(t['colour_shift'], 2)} |"
                     f" {n(ratio, 2)} | {n(t['detail_energy'], 2)} / {n(t['detail_corr'], 2)} |"
                     f" {100 * t['noise_mse']:.0f}% / {100 * t['noise_colour_shift']:.0f}% |")
        lines.append(line)
    return "\n".join(lines), [k for _, k in groups]

def per_scene_shift(scene_set, name):
    """The range over scenes of name's colour shift against the truth over the noisy input's."""
    parts = []
    for s in spps:
        ratios = []
        for scene in scene_set:
            i = images.get((scene, s))
            if not i or not f(i["noisy input"]["truth_colour_shift"]):
                continue
            ratios.append(f(i[name]["truth_colour_shift"]) / f(i["noisy input"]["truth_colour_shift"]))
        if ratios:
            parts.append((s, min(ratios), max(ratios), len(ratios)))
    return parts

def counts(k):
    total = sum(k)
    return f"{total} image{'s' if total != 1 else ''}: " + " and ".join(str(s) for s in spps) + " spp"

def scene_list(scene_set):
    have = [s for s in scene_set if s in found]
    missing = [s for s in scene_set if s not in found]
    text = ", ".join(s.replace("scene_", "") for s in have)
    return text + (f" (not found: {', '.join(missing)})" if missing else "")

print("""# Results

Today's scores of the shipped models, made by `scripts/make_results.sh docs/results.md`; do not
edit the figures by hand. How each column is measured is in [evaluation.md](evaluation.md).

The script runs, with the repository's models (`SPECDEN_MODELS=models`):

```sh
specden eval --dataset DATA --dataset OWN --scenes 1012-1015,3002-3003,5000-5001 \\
    --precision fp32 --per-scene --format csv
specden eval tests/data/texture64_spp0016.exr --ref tests/data/texture64_ref.exr --precision fp32
```

`DATA` is the pbrt-v4 dataset (`../shared/dataset/train`), `OWN` our own held-out renders
(`own_val/` beside it, else `${SPECDEN_DATA:-$HOME/.cache/specden}/renders/own_val`, see
[training.md](training.md)). Each
table averages its scenes per image, as `specden eval`'s own tables do, so the command given
with a table prints the same figures (to more decimals). The models, with the defaults:
SRd `models/srd.safetensors` and MC `models/mc.safetensors` (merged in `yxy_bt709`, the swaps
too), the all-in-one network `models/aio*.safetensors` (the default; one set of weights per set
of AOVs), the fast preview `models/fast.safetensors`. The colour networks are averaged over the
rotations of R, G, B (the fast preview runs one pass), and the colour anchor runs on every
network (the preview's with its own bounds). *detail* is the energy ratio / correlation of the
σ = 2 px high-pass of display luminance against the reference's.
""")

table, k = raw_table(VALIDATION, lambda o: not REDUCED.match(o), True)
print(f"""## Table 1 on the validation scenes

`specden eval --dataset DATA --scenes 1012-1015 --precision fp32`: scenes {scene_list(VALIDATION)} ({counts(k)}); the references have 512 spp and still show colour noise. Rows: (a) each output,
(b) the swaps with the ground truth's colour or luminance, (c) the merge built as a swap. The
paper's columns are its Table 1 (512–2048 spp renders, Intel Open Image Denoise as the secondary
denoiser).

{table}
""")

if have_own:
    table, k = raw_table(EIGHT, lambda o: True, False)
    print(f"""## All held-out scenes

`specden eval --dataset DATA --dataset OWN --scenes 1012-1015,3002-3003,5000-5001 --precision fp32`:
scenes {scene_list(EIGHT)} ({counts(k)}): the validation split, the dataset's textured 3002–3003
and our image-textured 5000–5001, none ever trained on. The rows "all-in-one, colour …" are the
default's models for renders with fewer AOVs, each run on the input cut to what it takes.

{table}
""")
else:
    print("""## All held-out scenes

Left out: our own held-out renders 5000–5001 (`OWN`) were not on the machine that made this page.
""")

table, k = truth_table(SIX)
print(f"""## Against the truth

`specden eval --dataset DATA --scenes 1012-1015,3002-3003 --precision fp32`, its tables
"against the truth": scenes {scene_list(SIX)} ({counts(k)}), each with a second, independent
reference `ref_b.exr`, so that the references' own noise is taken out of every squared-error
column. *shift / input* is the colour shift over the noisy input's; *ref. noise* the share of the
raw MSE / colour shift that was the references' noise.

{table}
""")
parts = per_scene_shift(SIX, "all-in-one")
if parts:
    text = " and ".join(f"{a:.2f}–{b:.2f}×" + (" the noisy input's" if i == 0 else "") + f" at {s} spp"
                        for i, (s, a, b, _) in enumerate(parts))
    print(f"Per scene (`--per-scene`), the default's colour shift against the truth is {text}.\n")

rows = list(csv.DictReader(open(grid_csv)))
noisy = next(r for r in rows if r["output"] == "noisy input")
print(f"""## Texture: the grid crop

`specden eval tests/data/texture64_spp0016.exr --ref tests/data/texture64_ref.exr --precision fp32`
(raw; a 64×64 crop of our scene 5001 at 16 spp, a grid wall whose lines the albedo shows; the
regression tests hold the models to margins on it). The noisy input: PSNR {n(f(noisy['psnr']), 2)},
MSE {n(f(noisy['mse']), 1)}.

| output | PSNR | MSE | C MSE | detail energy | detail corr |
|---|---|---|---|---|---|""")
for r in rows:
    if r["section"] != "a":
        continue
    print(f"| {NAMES.get(r['output'], r['output'])} | {n(f(r['psnr']), 2)} | {n(f(r['mse']), 1)} |"
          f" {n(f(r['chroma_mse']), 1)} | {n(f(r['detail_energy']), 2)} | {n(f(r['detail_corr']), 2)} |")

print("""
## Pictures

`scripts/make_figures.sh` makes these from the shipped models (fp32); a test reruns it against
the files.

Validation scene 1014 at 16 spp (the bundled example), left to right: noisy, SRd, MC, merged,
the default (all-in-one), reference:

![noisy, SRd, MC, merged, default, reference](figures/glass.png)

Our validation scene 5001 at 16 spp (a grid wall behind dispersive glass, a dotted floor): noisy,
merged, all-in-one (default), reference, the albedo the networks see:

![noisy, merged, all-in-one, reference, albedo](figures/texture.png)

A Blender 3.4 Cycles render (8 spp, 192×128) through *Image > Spectral Denoise* (the default),
and 256 spp (`blender -b --factory-startup -P scripts/make_blender_figure.py -- build/python
docs/figures/blender.png`):

![Blender: 8 spp, Spectral Denoise, 256 spp](figures/blender.png)""")
PY

if [ -n "$output" ]; then
  mv "$tmp/results.md" "$output.tmp" && mv "$output.tmp" "$output"
  echo "make_results.sh: wrote $output" >&2
else
  cat "$tmp/results.md"
fi
