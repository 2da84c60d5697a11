"""Assemble docs/evaluation.md from its templates and a run folder of the six eval scripts.

    python3 -m evaluation.eval_report.run_all RUN          # runs every eval script (~6 min)
    python3 -m evaluation.eval_report.build RUN docs/evaluation.md

RUN holds ``<script>.log`` (the script's stdout, then a line ``<script> <seconds> s``) and
``<script>.json``.  The tables are pasted verbatim from the logs; the numbers and verdicts in the
prose are computed from the JSON, never typed, so the report cannot drift from what ran.
"""
import json, re, sys
from pathlib import Path
HERE = Path(__file__).resolve().parent
run = Path(sys.argv[1])
out = Path(sys.argv[2])
prose = Path(sys.argv[3]) if len(sys.argv) > 3 else HERE / 'prose.txt'
head = (HERE / 'head.md').read_text()
sec = (HERE / 'sections.md').read_text()
doc = head.replace('@SECTIONS@', sec)
times = {}
logs = {}
for name in ['eval_raycast_vs_tagged','eval_interpolation','eval_colour_bands','eval_segmentation_figures','eval_performance_plots','eval_screenshots']:
    txt = (run / f'{name}.log').read_text()
    lines = []
    for l in txt.splitlines():
        m = re.fullmatch(rf'{name} ([\d.]+) s', l)
        if m:
            times[name] = float(m.group(1))
            continue
        lines.append(l.replace('/work/main/', '').replace(str(run) + '/', ''))
    logs[name] = '\n'.join(lines).strip()
def sections(txt):
    parts = re.split(r'\n(?=### )', '\n' + txt)
    return [p.strip() for p in parts if p.strip()]
def pick(name, prefix):
    return '\n\n'.join(s for s in sections(logs[name]) if s.startswith(prefix))
def strip_total(s):
    return '\n'.join(l for l in s.splitlines() if not l.startswith('(total')).strip()
blocks = {
 'raycast': strip_total(pick('eval_raycast_vs_tagged', '### real CT') + '\n\n' + pick('eval_raycast_vs_tagged', '### demo')),
 'beyond': strip_total(pick('eval_raycast_vs_tagged', '### beyond')),
 'interp': '\n'.join(l for l in logs['eval_interpolation'].splitlines() if not l.startswith('figure:')),
 'bands': strip_total('\n'.join(l for l in logs['eval_colour_bands'].splitlines() if not l.startswith('figures:'))),
 'phantom': pick('eval_segmentation_figures', '### phantom'),
 'seg2d': pick('eval_segmentation_figures', '### 2D'),
 'preproc': pick('eval_segmentation_figures', '### pre-processing'),
 'som': strip_total(pick('eval_segmentation_figures', '### SOM')),
 'perf': logs['eval_performance_plots'],
 'shots': logs['eval_screenshots'],
}
for k, v in blocks.items():
    doc = doc.replace(f'@BLOCK:{k}@', v)
tmap = {'T_RAYCAST':'eval_raycast_vs_tagged','T_INTERP':'eval_interpolation','T_BANDS':'eval_colour_bands','T_SEG':'eval_segmentation_figures','T_PERF':'eval_performance_plots','T_SHOTS':'eval_screenshots'}
for k, n in tmap.items():
    doc = doc.replace(f'@{k}@', f'{times[n]:.0f}')
I = json.loads((run/'eval_interpolation.json').read_text())
nmax = max(r['n'] for r in I['rows'])
last = {r['cell_class']: r for r in I['rows'] if r['n'] == nmax}
f = lambda x: f'{100*x:.1f}'
vals = {'SNAP2': f(last['2']['error']['snap']), 'NEAREST2': f(last['2']['error']['nearest']), 'RGBA2': f(last['2']['error']['rgba']),
        'SNAP3': f(last['>=3']['error']['snap']), 'NEAREST3': f(last['>=3']['error']['nearest']), 'MEMB3': f(last['>=3']['error']['membership']),
        'MEMBALL': f(last['all']['error']['membership']), 'SNAPALL': f(last['all']['error']['snap']),
        'FRAC3': f'{100*last[">=3"]["count"]/last["all"]["count"]:.1f}'}
B = json.loads((run/'eval_colour_bands.json').read_text())['datasets']
vals['RGBACT'] = f"{B['real CT']['rgba']['pct_object_pixels_no_object_colour']:.1f}"
demo = [k for k in B if k.startswith('demo')][0]
vals['RGBADEMO'] = f"{B[demo]['rgba']['pct_object_pixels_no_object_colour']:.1f}"
R = json.loads((run/'eval_raycast_vs_tagged.json').read_text())
panels = R['beyond']['panels']  # "beyond the paper" panels: CPU ms and samples per pixel
def panel(prefix):
    return next(v for k, v in panels.items() if k.startswith(prefix))
vals['BEYOND_NOSKIP_SPP'] = f"{panel('cost heat map, no')['samples_per_pixel']:.1f}"
vals['BEYOND_SKIP_SPP'] = f"{panel('cost heat map, brick')['samples_per_pixel']:.1f}"
vals['BEYOND_NOSKIP_MS'] = f"{panel('cost heat map, no')['cpu_ms']:.0f}"
vals['BEYOND_SKIP_MS'] = f"{panel('cost heat map, brick')['cpu_ms']:.0f}"
vals['BEYOND_CONTEXT_MS'] = f"{panel('+ context')['cpu_ms']:.0f}"
for k, v in vals.items():
    doc = doc.replace(f'@{k}@', v)
if prose:
    for m in re.finditer(r'^@@(\w+)@@\n(.*?)(?=^@@|\Z)', prose.read_text(), re.S | re.M):
        doc = doc.replace(f'@{m.group(1)}@', m.group(2).strip())
left = sorted(set(re.findall(r'@[A-Z_0-9:a-z]+@', doc)))
print('unfilled:', left)
out.write_text(doc)
print(json.dumps(vals))

# ---- second pass: prose that depends on the segmentation numbers (computed, not typed)
S = json.loads((run/'eval_segmentation_figures.json').read_text())
pre = {k: v['ari_vs_clean'] for k, v in S['preprocessing']['variants'].items()}
none, med, geq, cl = pre['none'], pre['median 3 (the default)'], pre['global equalisation + median'], pre['CLAHE + median']
ex = S['examples_2d']['images']
cof = ex['coffee']['ari_vs']
cam = ex['camera']['ari_vs']
doc = out.read_text()
lp = ("raises it to" if med > none else "lowers it to")
eq = (f"Histogram equalisation, the paper's example of pre-processing, helps further here: global equalisation before the median gives {geq:.3f}, the best of the four"
      if geq > med else
      f"Histogram equalisation, the paper's example of pre-processing, does *not* help on top of it here (global {geq:.3f})")
best = max(pre, key=pre.get)
prose_pre = (f"Pre-processing matters, as the paper's Fig. 22 says: with every filter off the degraded image gives ARI {none:.3f} "
             f"against the clean segmentation; the default 3³ median low-pass {lp} {med:.3f}. {eq}. CLAHE makes it worse "
             f"({cl:.3f}): on a noisy low-contrast image it amplifies the noise into texture in flat regions (sky, coat) that "
             "k-means then splits. The reference is our own segmentation of the clean image, which favours variants that keep "
             "the global intensity order — a CLAHE result can be a reasonable segmentation that merely differs from it.")
summ = (f"degraded camera image, ARI vs clean: {none:.3f} with no filter, {med:.3f} with the 3³ median low-pass, "
        f"{geq:.3f} adding global equalisation, {cl:.3f} adding CLAHE")
verdict = ("**matches** (equalisation + low-pass best); CLAHE hurts" if best == 'global equalisation + median'
           else "**matches** for the low-pass; equalisation does not help here" if best == 'median 3 (the default)'
           else "**differs**: no pre-processing helps here")
prose_2d = (f"On the CT slice our result is smoother than both baselines (fewer isolated pixels: the median low-pass and "
            f"the majority vote) and keeps fat, soft tissue and bone as large connected regions; on `camera` all three "
            f"partitions agree closely (ARI {cam['multi-Otsu']:.3f} / {cam['sklearn KMeans']:.3f}); on `coffee`, a colour "
            f"image, ours differs from both (ARI {cof['multi-Otsu']:.3f} / {cof['sklearn KMeans']:.3f}): the epsilon split "
            f"turns the k = 5 clusters into {ex['coffee']['objects']} spatially separate objects and the low-pass removes much of the "
            "wood-grain speckle that both per-pixel baselines keep. The paper's Figs. 18–20 show its method giving cleaner "
            "regions than its Reference 10; ours likewise gives cleaner regions than the per-pixel baselines, but without "
            "ground truth these images cannot say which partition is right — the phantom table does.")
for k, v in (('%%PRE%%', prose_pre), ('%%PRESUM%%', summ), ('%%PREVERDICT%%', verdict), ('%%SEG2D%%', prose_2d)):
    doc = doc.replace(k, v)
out.write_text(doc)
print('best preproc:', best, pre)

# ---- third pass: phantom prose from the table's JSON
rows = S['phantom_table']['rows']
def P(m):
    setting, method, field = m.group(1), m.group(2), m.group(3)
    r = rows[setting][method]
    return f"{(r['fg_ari'] if field == 'fg' else r['dice'][field]):.3f}"
def best_base(setting):
    return max(v['fg_ari'] for k, v in rows[setting].items() if k.endswith('+ vote'))
txt = (HERE / 'phantom_prose.txt').read_text()
txt = re.sub(r'\{P:([^:}]+):([^}]+):([^:}]+)\}', P, txt)
txt = re.sub(r'\{BB:(\w+)\}', lambda m: f"{best_base(m.group(1)):.3f}", txt)
wins = [s for s in ('easy', 'medium', 'hard') if rows[s]['default']['fg_ari'] > best_base(s)]
v = ("ours still scores highest on all three phantoms" if len(wins) == 3 else
     f"ours scores highest only on the {' and '.join(wins)} phantom{'s' if len(wins) > 1 else ''}" if wins else
     "ours does not beat them on any phantom")
txt = txt.replace('{BBVERDICT}', v)
doc = out.read_text().replace('%%PHANTOM%%', ' '.join(txt.split('\n')).replace('  ', ' '))
out.write_text(doc)
print('phantom wins:', wins, 'left braces:', re.findall(r'\{[A-Z]+:[^}]*\}', doc))
