#!/usr/bin/env python3
"""Runs a training recipe (models/recipes/NAME.json) to the end, resuming where it stopped.

    scripts/train/reproduce.py NAME|FILE [--install] [--dry-run] [--stop-at STAGE:STEP]
                                        [--train BIN] [--work DIR] [--threads N]
    scripts/train/reproduce.py NAME|FILE --stage STAGE [...]
    scripts/train/reproduce.py NAME|FILE --check

Each stage is one specden-train run. Its output, checkpoint, log and stamp live in
WORK/<recipe>/ (default $SPECDEN_DATA/train, $SPECDEN_DATA defaulting to
~/.cache/specden), outside the work tree, so that a new checkout resumes them. A stage
whose stamp (its options, its start's checksum, the data list's checksum and the
trainer's version) matches and whose output exists is skipped; one with a matching
checkpoint resumes from it (specden-train's resume is exact); anything else starts over.
--install copies the stages that ship (a "ships" path) into the repository.

Data roots in a recipe: "dataset:SUB" is $SPECDEN_DATASET/SUB (the pbrt-v4 dataset,
default ../shared/dataset beside the repository), "cache:SUB" is $SPECDEN_DATA/renders/SUB
(our own renders, scripts/render/render_missing.sh), "path:DIR" is DIR as given (tests).

A stage starts from an earlier stage ("init": "aio10"), another recipe's ("mc/mc4"), or a
committed weights file ("models/aio.safetensors@<commit>", read with git from this clone), so
that a stage can run in one session from what is committed. A stage may name data of its own
("data", the keys of the recipe's), in place of the recipe's. The exported file's metadata
names the recipe and stage, the stage's options' checksum and its start's; --check holds each
shipped file to its stage without training (files from before recipes recorded that are listed
as such, and pass).
"""
import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..'))
# Recipe keys that are not specden-train options.
STAGE_KEYS = {'name', 'init', 'ships', 'note', 'threads', 'data'}
RECIPE_KEYS = {'name', 'description', 'role', 'data', 'defaults', 'stages', 'history'}
DATA_KEYS = {'train', 'realisations', 'sequences', 'val_scenes', 'grey_scenes'}


def fail(msg):
    sys.exit(f'reproduce: {msg}')


def data_home():
    return os.environ.get('SPECDEN_DATA') or os.path.join(os.path.expanduser('~'), '.cache', 'specden')


def resolve_root(spec):
    kind, _, sub = spec.partition(':')
    if kind == 'dataset':
        base = os.environ.get('SPECDEN_DATASET') or os.path.join(REPO, '..', 'shared', 'dataset')
        return os.path.normpath(os.path.join(base, sub))
    if kind == 'cache':
        return os.path.normpath(os.path.join(data_home(), 'renders', sub))
    if kind == 'path':
        return os.path.normpath(os.path.join(REPO, sub)) if not os.path.isabs(sub) else sub
    fail(f'data root "{spec}": expected dataset:SUB, cache:SUB or path:DIR')


def load_recipe(name_or_file, folder=None):
    """A recipe by file, or by name in `folder` (the recipe that names it) or models/recipes."""
    path = name_or_file if name_or_file.endswith('.json') else os.path.join(folder or os.path.join(REPO, 'models', 'recipes'),
                                                                             name_or_file + '.json')
    try:
        with open(path, 'rb') as f:
            raw = f.read()
    except OSError as e:
        fail(f'{path}: {e.strerror}')
    try:
        recipe = json.loads(raw)
    except json.JSONDecodeError as e:
        fail(f'{path}: not JSON ({e})')
    check_recipe(recipe, path)
    return recipe, path, hashlib.sha256(raw).hexdigest()


def check_recipe(r, path):
    for k in r:
        if k not in RECIPE_KEYS:
            fail(f'{path}: unknown key "{k}" (expected one of {", ".join(sorted(RECIPE_KEYS))})')
    for k in ('name', 'data', 'stages'):
        if k not in r:
            fail(f'{path}: "{k}" is missing')
    for k in r['data']:
        if k not in DATA_KEYS:
            fail(f'{path}: data: unknown key "{k}"')
    if not r['data'].get('train'):
        fail(f'{path}: data.train names no folder')
    names = set()
    for s in r['stages']:
        if 'name' not in s or 'steps' not in s:
            fail(f'{path}: every stage needs a "name" and "steps": {s}')
        if s['name'] in names:
            fail(f'{path}: two stages named "{s["name"]}"')
        for k in s.get('data', {}):
            if k not in DATA_KEYS:
                fail(f'{path}: stage "{s["name"]}": data: unknown key "{k}"')
        if 'data' in s and not s['data'].get('train'):
            fail(f'{path}: stage "{s["name"]}": data.train names no folder')
        if s.get('init') and '@' in s['init']:
            pass  # a committed file: checked when it is read
        elif s.get('init') and '/' not in s['init'] and s['init'] not in names:
            fail(f'{path}: stage "{s["name"]}" starts from "{s["init"]}", which is not an earlier stage')
        names.add(s['name'])


def sha256_file(path, memo):
    st = os.stat(path)
    key = f'{path}\t{st.st_size}\t{st.st_mtime_ns}'
    if key not in memo:
        h = hashlib.sha256()
        with open(path, 'rb') as f:
            for block in iter(lambda: f.read(1 << 20), b''):
                h.update(block)
        memo[key] = h.hexdigest()
    return memo[key]


def stage_data(recipe, stage):
    """The data a stage reads: its own, else the recipe's."""
    return stage.get('data') or recipe['data']


def data_files(data):
    """(label, path) of every image the trainer may read, in a stable order."""
    out = []
    roots = ([('train', s) for s in data['train']] + [('realisations', s) for s in data.get('realisations', [])] +
             [('sequences', s) for s in data.get('sequences', [])])
    for kind, spec in roots:
        root = resolve_root(spec)
        if not os.path.isdir(root):
            fail(f'{spec}: {root} is not a folder (render it with scripts/render/render_missing.sh, '
                 'or set SPECDEN_DATASET / SPECDEN_DATA)')
        for scene in sorted(os.listdir(root)):
            d = os.path.join(root, scene)
            if not scene.startswith('scene_') or not os.path.isdir(d):
                continue
            for f in sorted(os.listdir(d)):
                if f.endswith('.exr') and '.tmp' not in f:
                    out.append((f'{spec}/{scene}/{f}', os.path.join(d, f)))
    return out


def data_checksum(data, memo):
    files = data_files(data)
    if not files:
        fail('the data folders hold no scene')
    lines = ''.join(f'{label} {sha256_file(p, memo)}\n' for label, p in files)
    return hashlib.sha256(lines.encode()).hexdigest(), len(files)


def stage_options(recipe, stage):
    opts = {k: v for k, v in recipe.get('defaults', {}).items() if k not in STAGE_KEYS}
    opts.update({k: v for k, v in stage.items() if k not in STAGE_KEYS})
    return opts


def committed_file(spec, work, memo):
    """PATH@COMMIT: the file as committed, copied into the work folder once."""
    path, _, commit = spec.rpartition('@')
    if not path or not commit:
        fail(f'init "{spec}": expected PATH@COMMIT')
    out = os.path.join(work, 'init-' + path.replace('/', '_') + '@' + commit)
    if not os.path.exists(out):
        try:
            blob = subprocess.run(['git', '-C', REPO, 'show', f'{commit}:{path}'], check=True,
                                  capture_output=True).stdout
        except (OSError, subprocess.CalledProcessError) as e:
            err = getattr(e, 'stderr', b'') or b''
            fail(f'init "{spec}": git cannot read {path} at {commit}: {err.decode(errors="replace").strip() or e}')
        with open(out + '.tmp', 'wb') as f:
            f.write(blob)
        os.replace(out + '.tmp', out)
    return out


def options_sha(opts, data):
    return hashlib.sha256(json.dumps({'options': opts, 'data': data}, sort_keys=True).encode()).hexdigest()


def command(train, data, stage, opts, out, ckpt, init_file, meta):
    cmd = [train]
    for spec in data['train']:
        cmd += ['--data', resolve_root(spec)]
    for spec in data.get('realisations', []):
        cmd += ['--realisations', resolve_root(spec)]
    for spec in data.get('sequences', []):
        cmd += ['--sequences', resolve_root(spec)]
    if 'val_scenes' in data:
        cmd += ['--val-scenes', data['val_scenes']]
    if 'grey_scenes' in data:
        cmd += ['--grey-scenes', data['grey_scenes']]
    for k, v in opts.items():
        flag = '--' + k.replace('_', '-')
        if v is True:
            cmd.append(flag)
        elif v is not False and v is not None:
            cmd += [flag, str(v)]
    if init_file:
        cmd += ['--init', init_file]
    for k, v in meta.items():
        cmd += ['--meta', f'{k}={v}']
    cmd += ['--checkpoint', ckpt, '-o', out]
    return cmd


def trainer_version(train):
    try:
        return hashlib.sha256(open(shutil.which(train) or train, 'rb').read()).hexdigest()[:16]
    except OSError:
        fail(f'{train}: no such program (build specden first, or pass --train)')


def run_recipe(a, name_or_file, until=None, depth=0, folder=None):
    """Runs a recipe's stages (up to `until`), returning each stage's output file."""
    if depth > 8:
        fail(f'{name_or_file}: recipes start from each other in a cycle')
    recipe, path, recipe_sha = load_recipe(name_or_file, folder)
    work = os.path.join(a.work, recipe['name'])
    os.makedirs(work, exist_ok=True)
    memo_path = os.path.join(work, 'checksums.json')
    memo = json.load(open(memo_path)) if os.path.exists(memo_path) else {}
    version = trainer_version(a.train)
    print(f'reproduce: recipe {recipe["name"]} ({os.path.relpath(path, REPO)}, sha256 {recipe_sha[:12]}); '
          f'work {work}', flush=True)
    data_shas = {}

    def checksum_of(data):
        key = json.dumps(data, sort_keys=True)
        if key not in data_shas:
            data_shas[key] = data_checksum(data, memo)
            with open(memo_path + '.tmp', 'w') as f:
                json.dump(memo, f)
            os.replace(memo_path + '.tmp', memo_path)
            print(f'reproduce: data {", ".join(data["train"])}: {data_shas[key][1]} images, '
                  f'list sha256 {data_shas[key][0][:12]}', flush=True)
        return data_shas[key][0]
    stop_stage, _, stop_step = a.stop_at.partition(':')

    done = {}
    for stage in recipe['stages']:
        name = stage['name']
        opts = stage_options(recipe, stage)
        out = os.path.join(work, name + '.safetensors')
        ckpt = os.path.join(work, name + '.ckpt')
        if depth == 0 and a.stage and name != a.stage:
            done[name] = out  # not run: a later stage that starts from it needs it made first
            continue
        init = stage.get('init')
        data = stage_data(recipe, stage)
        if init and '@' in init:  # a committed weights file
            init_file = committed_file(init, work, memo)
        elif init and '/' in init:  # another recipe's stage: run that recipe up to it first
            other, _, other_stage = init.partition('/')
            outputs = run_recipe(a, other, other_stage, depth + 1, os.path.dirname(path))
            if outputs is None:
                return None
            init_file = outputs[other_stage]
        else:
            init_file = done[init] if init else None
            if init_file and a.stage and not os.path.exists(init_file):
                fail(f'{recipe["name"]}/{name} starts from {init}, which is not made yet ({init_file})')
        init_sha = sha256_file(init_file, memo) if init_file and os.path.exists(init_file) else '-'
        # A committed still network for a sequence's first frames, as the start is read.
        run_opts, stamp_still = opts, None
        if '@' in str(opts.get('still_model', '')):
            still = committed_file(opts['still_model'], work, memo)
            run_opts = dict(opts, still_model=still)
            stamp_still = sha256_file(still, memo)
        data_sha = checksum_of(data)
        meta = {'recipe': f'{recipe["name"]}/{name}', 'recipe_sha256': recipe_sha, 'data_sha256': data_sha,
                'stage_sha256': options_sha(opts, data), 'init': init or '-', 'init_sha256': init_sha}
        # What the stage's result depends on. The trainer's build is recorded, not compared:
        # a rebuilt binary trains the same way, and a finished stage stays finished.
        stamp = {'options': opts, 'data': data, 'init_sha256': init_sha, 'data_sha256': data_sha}
        if stamp_still:
            stamp['still_model_sha256'] = stamp_still
        stamp_path = os.path.join(work, name + '.stamp')
        try:
            old = json.load(open(stamp_path))
            old.pop('trainer', None)
        except (OSError, ValueError):
            old = None
        same = old == stamp
        done[name] = out
        if same and os.path.exists(out):
            print(f'reproduce: {recipe["name"]}/{name}: done, skipped', flush=True)
        else:
            cmd = command(a.train, data, stage, run_opts, out, ckpt, init_file, meta)
            if same and os.path.exists(ckpt):
                cmd += ['--resume', ckpt]
                print(f'reproduce: {recipe["name"]}/{name}: resuming from {ckpt}', flush=True)
            elif not a.dry_run:
                for stale in (out, ckpt):
                    if os.path.exists(stale):
                        os.remove(stale)
            if stop_stage == name:
                cmd += ['--stop-at', stop_step]
            print('reproduce: ' + ' '.join(cmd), flush=True)
            if not a.dry_run:
                with open(stamp_path + '.tmp', 'w') as f:
                    json.dump(dict(stamp, trainer=version), f, sort_keys=True)
                os.replace(stamp_path + '.tmp', stamp_path)
                env = dict(os.environ)
                threads = a.threads or stage.get('threads') or recipe.get('defaults', {}).get('threads')
                if threads:
                    env['OMP_NUM_THREADS'] = str(threads)
                log_path = os.path.join(work, name + '.log')
                with open(log_path, 'a') as log:
                    rc = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)
                if rc != 0:
                    fail(f'{recipe["name"]}/{name}: specden-train failed (exit {rc}); see {log_path}')
                if stop_stage == name:
                    print(f'reproduce: stopped {name} at step {stop_step}; run again to resume', flush=True)
                    return None
        if name == until:
            return done
    if until:
        fail(f'{recipe["name"]}: no stage "{until}"')
    if depth == 0 and a.stage:
        if a.stage not in done:
            fail(f'{recipe["name"]}: no stage "{a.stage}"')
        print(f'reproduce: stage {recipe["name"]}/{a.stage} complete: {done[a.stage]}', flush=True)
        return done
    if depth == 0 and a.install and not a.dry_run:
        for stage in recipe['stages']:
            if stage.get('ships'):
                dst = os.path.join(REPO, stage['ships'])
                shutil.copyfile(done[stage['name']], dst + '.tmp')
                os.replace(dst + '.tmp', dst)
                print(f'reproduce: installed {stage["ships"]}', flush=True)
    print(f'reproduce: recipe {recipe["name"]} complete', flush=True)
    return done


def safetensors_metadata(path):
    import struct
    try:
        with open(path, 'rb') as f:
            n = struct.unpack('<Q', f.read(8))[0]
            return json.loads(f.read(n)).get('__metadata__', {})
    except (OSError, ValueError, struct.error) as e:
        fail(f'{path}: not a readable safetensors file ({e})')


def check_recipe_files(name_or_file):
    """Holds each shipped file of a recipe to its stage; returns the number of mismatches."""
    recipe, path, _ = load_recipe(name_or_file)
    bad = 0
    for stage in recipe['stages']:
        if not stage.get('ships'):
            continue
        shipped = os.path.join(REPO, stage['ships'])
        label = f'{recipe["name"]}/{stage["name"]} -> {stage["ships"]}'
        if not os.path.exists(shipped):
            print(f'check: {label}: MISSING')
            bad += 1
            continue
        meta = safetensors_metadata(shipped)
        if 'recipe' not in meta:
            print(f'check: {label}: from before recipes recorded their stage (provenance: '
                  f'{meta.get("provenance", "none")[:80]}...)')
            continue
        problems = []
        if meta['recipe'] != f'{recipe["name"]}/{stage["name"]}':
            problems.append(f'made by stage {meta["recipe"]}')
        opts, data = stage_options(recipe, stage), stage_data(recipe, stage)
        if meta.get('stage_sha256') != options_sha(opts, data):
            problems.append("the stage's options or data changed since it was trained")
        init = stage.get('init') or '-'
        if meta.get('init') != init:
            problems.append(f'started from {meta.get("init")}, the recipe says {init}')
        elif '@' in init:
            ipath, _, commit = init.rpartition('@')
            try:
                blob = subprocess.run(['git', '-C', REPO, 'show', f'{commit}:{ipath}'], check=True,
                                      capture_output=True).stdout
                if hashlib.sha256(blob).hexdigest() != meta.get('init_sha256'):
                    problems.append(f'its start is not {init}')
            except (OSError, subprocess.CalledProcessError):
                problems.append(f'{init} cannot be read from this clone')
        if problems:
            print(f'check: {label}: MISMATCH: ' + '; '.join(problems))
            bad += 1
        else:
            print(f'check: {label}: matches (data list sha256 {meta.get("data_sha256", "?")[:12]})')
    return bad


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('recipe', nargs='?', default='all', help='a recipe name or file; "all" with --check')
    ap.add_argument('--check', action='store_true',
                    help="hold each shipped file to its recipe stage, without training; exit 1 on a mismatch")
    ap.add_argument('--install', action='store_true', help='copy the shipped stages into the repository')
    ap.add_argument('--dry-run', action='store_true', help='print the commands and what would be skipped')
    ap.add_argument('--stop-at', default='', help='STAGE:STEP: stop that stage there with a checkpoint (a job with a time limit)')
    ap.add_argument('--train', default=os.path.join(REPO, 'build', 'plugin', 'specden-train'))
    ap.add_argument('--work', default=os.path.join(data_home(), 'train'))
    ap.add_argument('--stage', default='', help='run this stage alone (one that starts from a committed file, or '
                    'from a stage already made in the work folder)')
    ap.add_argument('--threads', type=int, default=0, help="OpenMP threads (default: the recipe's, else all)")
    a = ap.parse_args()
    if a.check:
        folder = os.path.join(REPO, 'models', 'recipes')
        names = sorted(f[:-5] for f in os.listdir(folder) if f.endswith('.json')) if a.recipe == 'all' else [a.recipe]
        sys.exit(1 if sum(check_recipe_files(n) for n in names) else 0)
    if a.recipe == 'all':
        fail('name a recipe to run')
    run_recipe(a, a.recipe)


if __name__ == '__main__':
    main()
