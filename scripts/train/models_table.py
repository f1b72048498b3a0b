#!/usr/bin/env python3
"""The shipped models as a table, made from their recipes (models/recipes/*.json).

    scripts/train/models_table.py            print the markdown table
    scripts/train/models_table.py --check    also check every shipped file against its recipe:
                                             its step count, and each run its provenance records
                                             (loss, steps, batch, crop, lr, warm-up, seed)
    scripts/train/models_table.py --update FILE
                                             rewrite the table between FILE's markers
"""
import json
import os
import re
import struct
import subprocess
import sys

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..'))
BEGIN, END = '<!-- models table: begin (scripts/train/models_table.py) -->', '<!-- models table: end -->'
RUN = re.compile(r'loss ([^;]+); (\w+); (\d+) steps, batch (\d+), crop (\d+), lr ([\d.e+-]+), warm-up (\d+), seed (\d+)')


def metadata(path):
    with open(path, 'rb') as f:
        n = struct.unpack('<Q', f.read(8))[0]
        return json.loads(f.read(n)).get('__metadata__', {})


def committed_metadata(spec):
    """The metadata of PATH@COMMIT, read with git from this clone."""
    path, _, commit = spec.rpartition('@')
    blob = subprocess.run(['git', '-C', REPO, 'show', f'{commit}:{path}'], check=True, capture_output=True).stdout
    n = struct.unpack('<Q', blob[:8])[0]
    return json.loads(blob[8:8 + n]).get('__metadata__', {})


def recipes():
    d = os.path.join(REPO, 'models', 'recipes')
    out = {}
    for f in sorted(os.listdir(d)):
        if f.endswith('.json'):
            r = json.load(open(os.path.join(d, f)))
            out[r['name']] = r
    return out


def lineage(all_recipes, recipe, stage_name):
    """The stages that make `stage_name`, first to last, with each one's options."""
    stages = {s['name']: s for s in recipe['stages']}
    chain = []
    s = stages[stage_name]
    while True:
        opts = {k: v for k, v in recipe.get('defaults', {}).items()}
        opts.update(s)
        chain.append(opts)
        init = s.get('init')
        if not init:
            break
        if '@' in init:  # a committed file: its own steps, its runs recorded in it
            before = {'name': init, 'steps': int(committed_metadata(init).get('train_steps', 0)), 'committed': True}
            return [before] + chain[::-1]
        if '/' in init:
            other, _, other_stage = init.partition('/')
            return lineage(all_recipes, all_recipes[other], other_stage) + chain[::-1]
        s = stages[init]
    return chain[::-1]


def loss_text(o):
    loss = o['loss']
    if loss in ('luma-chroma', 'mix-luma-chroma'):
        return f'{loss} (Y {o.get("luma_weight", 1):g}, U V {o.get("chroma_weight", 1):g})'
    return loss


def check(all_recipes):
    problems = []
    for r in all_recipes.values():
        for s in r['stages']:
            if not s.get('ships'):
                continue
            path = os.path.join(REPO, s['ships'])
            if not os.path.exists(path):
                problems.append(f'{s["ships"]}: recipe {r["name"]} ships it, but it is not there')
                continue
            m = metadata(path)
            chain = lineage(all_recipes, r, s['name'])
            total = sum(int(o['steps']) for o in chain)
            if str(total) != m.get('train_steps'):
                problems.append(f'{s["ships"]}: {m.get("train_steps")} steps, its recipe makes {total}')
            if m.get('features') != chain[-1].get('features'):
                problems.append(f'{s["ships"]}: takes {m.get("features")}, its recipe {chain[-1].get("features")}')
            net = json.loads(m.get('network', '{}')).get('name')
            if net != chain[-1].get('net'):
                problems.append(f'{s["ships"]}: network {net}, its recipe {chain[-1].get("net")}')
            # The provenance lists the runs last first; the oldest runs predate its format.
            runs = RUN.findall(m.get('provenance', ''))
            for run, o in zip(runs, [o for o in reversed(chain) if not o.get('committed')]):
                loss, _, steps, batch, crop, lr, warmup, seed = run
                want = (loss_text(o) if '(' in loss else o['loss'], str(o['steps']), str(o['batch']), str(o['crop']),
                        float(o['lr']), str(o['warmup']), str(o['seed']))
                got = (loss, steps, batch, crop, float(lr), warmup, seed)
                if want != got:
                    problems.append(f'{s["ships"]}: stage {o["name"]} of the recipe is {want}, the file records {got}')
    return problems


def table(all_recipes):
    rows = ['| file | role | network | inputs | stages (steps × batch × crop) | loss of the last stage | '
            'validation PSNR / SSIM (trainer, one pass) |',
            '|---|---|---|---|---|---|---|']
    for r in all_recipes.values():
        for s in r['stages']:
            if not s.get('ships'):
                continue
            chain = lineage(all_recipes, r, s['name'])
            last = chain[-1]
            total = sum(int(o['steps']) for o in chain)
            path = os.path.join(REPO, s['ships'])
            m = metadata(path) if os.path.exists(path) else {}
            score = (f'{float(m["val_psnr"]):.2f} dB / {float(m["val_ssim"]):.3f}' if 'val_psnr' in m else '–')
            rows.append(f'| `{s["ships"]}` | {r.get("role", "")} | {last["net"]} | {last["features"].replace(",", ", ")} | '
                        f'`{r["name"]}`: {len(chain)} stages, {total} × {last["batch"]} × {last["crop"]}² | '
                        f'{loss_text(last)} | {score} |')
    return '\n'.join(rows) + '\n'


def main():
    all_recipes = recipes()
    args = sys.argv[1:]
    if args[:1] == ['--check']:
        problems = check(all_recipes)
        for p in problems:
            print('models_table: ' + p)
        if problems:
            sys.exit(1)
        print(f'models_table: every shipped model agrees with its recipe ({len(all_recipes)} recipes)')
        return
    if args[:1] == ['--update']:
        path = args[1]
        text = open(path).read()
        if BEGIN not in text or END not in text:
            sys.exit(f'models_table: {path} has no table markers')
        head, rest = text.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
        new = head + BEGIN + '\n' + table(all_recipes) + END + tail
        if new != text:
            with open(path + '.tmp', 'w') as f:
                f.write(new)
            os.replace(path + '.tmp', path)
        return
    if args[:1] == ['--current']:  # is FILE's table what the recipes make?
        text = open(args[1]).read()
        if BEGIN + '\n' + table(all_recipes) + END not in text:
            sys.exit(f'models_table: the table in {args[1]} is not what the recipes make; '
                     f'run scripts/train/models_table.py --update {args[1]}')
        return
    sys.stdout.write(table(all_recipes))


if __name__ == '__main__':
    main()
