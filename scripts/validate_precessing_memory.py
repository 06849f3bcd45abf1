#!/usr/bin/env python
"""The memory of precessing binaries: the tables of docs/validation.md §10 (issue 32, items 1 and 2).

Usage:  python scripts/validate_precessing_memory.py [--out FILE.md] [--quick]

It prints, as Markdown tables:

1. memforecast's energy-flux memory (``mf.memory_modes``, docs/physics.md §12) against sxs's ``J_E`` on the
   same untapered L0-frame modes of 6 precessing binaries x 2 backends (SEOBNRv5PHM, IMRPhenomTPHM), per
   (l, m): the relative error of the final value and of the L2 norm over the segment; (1b) the same
   against gwmemory's ``time_domain_memory`` at dt = 0.1 M (gwmemory's derivatives are second order);
2. the five-term truncation (the paper's, docs/physics.md §3) against the full sum for SEOBNRv5HM's modes (aligned): each
   product's share of the final (2,0) memory and the SNR_mem of the five-term, the full (2,0) and all modes;
3. each precessing model against its aligned sibling for spins along L (same binary, energy-flux memory);
4. the reference binary (M 1e6 Msun, q 1.5, |chi| 0.4, ``snr`` defaults otherwise) with both spins tilted by
   0, 30, 60, 90 degrees in the x-z plane of the L0 frame, on both backends: SNR_tot, SNR_mem, SNR_mem per
   memory mode, and the same binary with its spins flattened to z (the same model);
5. the seconds of one waveform of each backend (warm, median of 5, wall and CPU; aligned siblings in the
   same run).
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import time

import numpy as np

import memforecast as mf
from memforecast.physics.memory import MEMORY_TERMS, mode_derivatives
from memforecast.physics.memory_modes import coefficient_table
from memforecast.physics.params import REFERENCE_BINARY
from memforecast.physics.strain import complete_modes
from memforecast.physics.validation import gwmemory_memory_modes, sxs_memory_modes
from memforecast.physics.waveforms import generate_modes

PRECESSING = ("SEOBNRv5PHM", "IMRPhenomTPHM")
SIBLING = {"SEOBNRv5PHM": "SEOBNRv5HM", "IMRPhenomTPHM": "IMRPhenomTHM"}
#: (q, chi1, chi2) of the sxs comparison: spin vectors in the L0 frame at the reference frequency.
SXS_BINARIES = (
    (1.5, (0.4 * math.sin(math.pi / 3), 0.0, 0.2), (0.4 * math.sin(math.pi / 3), 0.0, 0.2)),
    (3.0, (0.9, 0.0, 0.0), (0.0, 0.0, 0.0)),
    (2.0, (0.5, 0.1, 0.3), (-0.2, 0.4, 0.0)),
    (4.0, (0.6, -0.3, -0.4), (0.3, 0.3, 0.5)),
    (1.2, (0.0, 0.7, 0.2), (0.7, 0.0, -0.2)),
    (6.0, (0.8, 0.0, 0.3), (0.0, 0.0, 0.0)),
)
ALIGNED = ((1.5, 0.4, 0.4), (1.0, 0.0, 0.0), (3.0, 0.6, 0.6), (8.0, -0.6, -0.6), (3.0, 0.9, 0.5))
BINARY = {k: v for k, v in REFERENCE_BINARY.items() if k not in ("chi1z", "chi2z")}


def raw(model, q, chi1, chi2, dt=0.5):
    """Untapered L0-frame modes (what the memory is computed from)."""
    return generate_modes(model, q, chi1[2], chi2[2], taper=False, dt=dt, chi1_inplane=chi1[:2],
                          chi2_inplane=chi2[:2])


def sxs_table(binaries, reference=sxs_memory_modes, dt=0.5):
    rows, worst = [], {}
    for model in PRECESSING:
        for q, chi1, chi2 in binaries:
            times, modes = raw(model, q, chi1, chi2, dt)
            ours = mf.memory_modes(times, modes, ell_max=4)
            theirs = reference(times, modes)
            final20 = abs(theirs[(2, 0)][-1])
            case_final = case_l2 = 0.0
            for lm, h in ours.items():
                other = theirs[lm]
                final = abs(h[-1] - other[-1]) / abs(other[-1]) if abs(other[-1]) > 0 else 0.0
                l2 = np.linalg.norm(h - other) / np.linalg.norm(other) if np.linalg.norm(other) > 0 else 0.0
                size = abs(other[-1]) / final20
                entry = worst.setdefault(lm, [0.0, 0.0, 0.0, 0.0])
                entry[2] = max(entry[2], size)
                entry[3] = max(entry[3], abs(h[-1] - other[-1]) / final20)
                if size >= 0.01:  # the modes that carry memory: errors relative to themselves
                    entry[0], entry[1] = max(entry[0], final), max(entry[1], l2)
                    case_final, case_l2 = max(case_final, final), max(case_l2, l2)
            rows.append((model, q, chi1, chi2, final20, case_final, case_l2))
    out = ["| model | q | chi1 | chi2 | abs h20 final (reference) | worst final rel. | worst L2 rel. |", "|---|---|---|---|---|---|---|"]
    for model, q, chi1, chi2, final20, f, l2 in rows:
        out.append(f"| {model} | {q:g} | {fmt(chi1)} | {fmt(chi2)} | {final20:.5g} | {f:.1e} | {l2:.1e} |")
    out += ["", "| (l, m) | largest abs final / abs h20 final | worst final rel. | worst L2 rel. | worst abs final diff / abs h20 final |",
            "|---|---|---|---|---|"]
    for lm, (f, l2, size, absolute) in sorted(worst.items()):
        tag = "" if size >= 0.01 else " (below 1 % of h20: not carried)"
        out.append(f"| {lm} | {size:.3g} | {f:.1e}{tag} | {l2:.1e} | {absolute:.1e} |")
    return "\n".join(out)


def fmt(vector):
    return "(" + ", ".join(f"{c:.3g}" for c in vector) + ")"


def term_shares(times, modes):
    """Each product's share of the final full-sum (2,0) memory: {label: value}, m < 0 partners folded in."""
    complete = complete_modes(modes)
    keys = tuple(sorted(complete))
    derivatives = mode_derivatives(times, complete)
    dt = np.diff(times)
    shares = {}
    for i, j, fed in coefficient_table(keys, 4):
        for l, m, c in fed:
            if (l, m) != (2, 0):
                continue
            product = c * derivatives[keys[i]] * np.conj(derivatives[keys[j]])
            value = float(np.real(np.sum(0.5 * (product[1:] + product[:-1]) * dt)))
            a, b = sorted([(keys[i][0], abs(keys[i][1])), (keys[j][0], abs(keys[j][1]))], reverse=True)
            label = f"{a[0]}{a[1]}" if a == b else f"{b[0]}{b[1]}x{a[0]}{a[1]}"
            shares[label] = shares.get(label, 0.0) + value
    return shares


def five_term_table():
    names = {"22": "22", "21": "21", "22x32": "22x32", "33x43": "33x43", "44": "44"}
    lines = []
    head = "| q | chi1z | chi2z | " + " | ".join(names) + " | left out (sum) | largest left out | SNR_mem five-term | SNR_mem full (2,0) | SNR_mem full, all modes |"
    lines += [head, "|" + "---|" * (head.count("|") - 1)]
    for q, c1, c2 in ALIGNED:
        times, modes = generate_modes("SEOBNRv5HM", q, c1, c2, taper=False)
        shares = term_shares(times, modes)
        total = sum(shares.values())
        five = {n: shares.get(n, 0.0) for n in names}
        left = {k: v for k, v in shares.items() if k not in names}
        biggest = max(left, key=lambda k: abs(left[k]))
        binary = dict(BINARY, q=q)
        r5 = mf.compute_snr(**binary, chi1z=c1, chi2z=c2)
        rf = mf.compute_snr(**binary, chi1z=c1, chi2z=c2, memory_terms="energy-flux")
        cells = " | ".join(f"{100 * v / total:.3f} %" for v in five.values())
        lines.append(f"| {q:g} | {c1:g} | {c2:g} | {cells} | {100 * sum(left.values()) / total:.3f} % | "
                     f"{biggest} {100 * left[biggest] / total:.3f} % | {r5.snr_mem:.5g} | {rf.snr_mem_modes[(2, 0)]:.5g} | "
                     f"{rf.snr_mem:.5g} |")
    return "\n".join(lines)


def sibling_table():
    lines = ["| model | sibling | q | chi1z | chi2z | SNR_tot rel. diff | SNR_mem rel. diff | (2,0) SNR rel. diff |",
             "|---|---|---|---|---|---|---|---|"]
    for model in PRECESSING:
        for q, c1, c2 in ALIGNED:
            binary = dict(BINARY, q=q)
            p = mf.compute_snr(**binary, chi1=(0.0, 0.0, c1), chi2=(0.0, 0.0, c2), model=model)
            a = mf.compute_snr(**binary, chi1z=c1, chi2z=c2, model=SIBLING[model], memory_terms="energy-flux")
            lines.append(f"| {model} | {SIBLING[model]} | {q:g} | {c1:g} | {c2:g} | {p.snr_tot / a.snr_tot - 1:.1e} | "
                         f"{p.snr_mem / a.snr_mem - 1:.1e} | {p.snr_mem_modes[(2, 0)] / a.snr_mem_modes[(2, 0)] - 1:.1e} |")
    return "\n".join(lines)


SHOWN = ((2, 0), (2, 1), (2, -1), (2, 2), (2, -2), (3, 1), (3, -1), (3, 0), (4, 0), (4, 2))


def tilt_table(tilts=(0, 30, 60, 90)):
    head = ("| model | tilt | SNR_tot | SNR_mem | SNR_tot flat | SNR_mem flat | SNR_mem / flat | "
            + " | ".join(f"{lm}" for lm in SHOWN) + " |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for model in PRECESSING:
        for tilt in tilts:
            theta = math.radians(tilt)
            chi = (0.4 * math.sin(theta), 0.0, 0.4 * math.cos(theta))
            r = mf.compute_snr(**BINARY, chi1=chi, chi2=chi, model=model)
            flat = mf.compute_snr(**BINARY, chi1=(0.0, 0.0, chi[2]), chi2=(0.0, 0.0, chi[2]), model=model)
            modes = " | ".join(f"{r.snr_mem_modes[lm]:.3g}" for lm in SHOWN)
            lines.append(f"| {model} | {tilt} | {r.snr_tot:.5g} | {r.snr_mem:.4g} | {flat.snr_tot:.5g} | "
                         f"{flat.snr_mem:.4g} | {r.snr_mem / flat.snr_mem:.3f} | {modes} |")
    return "\n".join(lines)


def timing_table(repeats=5):
    chi = (0.4 * math.sin(math.pi / 3), 0.0, 0.2)
    cases = [("SEOBNRv5PHM", chi), ("SEOBNRv5HM", (0, 0, 0.2)), ("IMRPhenomTPHM", chi), ("IMRPhenomTHM", (0, 0, 0.2))]
    for model, c in cases:  # warm: imports, numba and pyseobnr's compilation
        raw(model, 1.5, c, c)
    samples = {model: [] for model, _ in cases}
    for _ in range(repeats):  # alternating, paired
        for model, c in cases:
            wall, cpu = time.perf_counter(), time.process_time()
            times, modes = raw(model, 1.5, c, c)
            samples[model].append((time.perf_counter() - wall, time.process_time() - cpu, times.size, len(modes)))
    lines = ["| model | wall s (median of 5) | CPU s (median) | samples | modes |", "|---|---|---|---|---|"]
    for model, values in samples.items():
        lines.append(f"| {model} | {statistics.median(v[0] for v in values):.3f} | "
                     f"{statistics.median(v[1] for v in values):.3f} | {values[0][2]} | {values[0][3]} |")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="also write the tables to this Markdown file")
    parser.add_argument("--quick", action="store_true", help="2 binaries in the sxs table (a smoke run)")
    args = parser.parse_args()
    sections = [
        ("1. Energy-flux memory vs sxs J_E (untapered L0-frame modes, dt = 0.5 M)",
         lambda: sxs_table(SXS_BINARIES[:2] if args.quick else SXS_BINARIES)),
        ("1b. Energy-flux memory vs gwmemory's time_domain_memory (the same modes at dt = 0.1 M)",
         lambda: sxs_table(SXS_BINARIES[:2] if args.quick else SXS_BINARIES, gwmemory_memory_modes, 0.1)),
        ("2. Five-term truncation vs the full sum, SEOBNRv5HM (share of the final (2,0) memory; SNRs of the reference "
         "binary's extrinsic parameters)", five_term_table),
        ("3. Precessing models vs their aligned siblings, spins along L (energy-flux memory)", sibling_table),
        ("4. Reference binary, both spins (|chi| = 0.4) tilted in the x-z plane of the L0 frame", tilt_table),
        ("5. One waveform (10-cycle segment, q = 1.5, tilt 60 deg; warm)", timing_table),
    ]
    text = [f"memforecast {mf.__version__}; CPU: {platform.processor() or platform.machine()}"]
    for title, make in sections:
        start = time.perf_counter()
        table = make()
        text.append(f"\n### {title}\n\n{table}\n\n({time.perf_counter() - start:.0f} s)")
        print(text[-1], flush=True)
    if args.out:
        with open(args.out, "w") as handle:
            handle.write("\n".join(text) + "\n")


if __name__ == "__main__":
    main()
