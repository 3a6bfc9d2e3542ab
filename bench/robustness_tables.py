#!/usr/bin/env python3
"""Tables of robustness_sweep's CSV files: one row per family, type and style, the totals per
family, and the worst scans by each measure.

    python3 bench/robustness_tables.py sculpted.csv heightfield.csv > robustness.md
"""
import csv
import statistics
import sys


def load(paths):
    rows = []
    for path in paths:
        with open(path) as f:
            rows += list(csv.DictReader(f))
    return rows


def num(row, key):
    return float(row[key])


def summary(rows):
    return {
        "scans": len(rows),
        "printable": sum(int(r["printable"]) for r in rows),
        "volume": sum(int(r["volume"]) for r in rows),
        # Older files have no volume_for_thickness column.
        "for_thickness": sum(int(r["volume_for_thickness"]) for r in rows) if all("volume_for_thickness" in r for r in rows) else None,
        "within_median": statistics.median(num(r, "thickness_within") for r in rows),
        "within_worst": min(num(r, "thickness_within") for r in rows),
        "within_95": sum(num(r, "thickness_within") >= 0.95 for r in rows),
        "ridge_worst": max(num(r, "ridge_median") for r in rows),
        "depth_worst": max(num(r, "penetration_p99") for r in rows),
        "attainable_median": statistics.median(num(r, "thickness_attainable") for r in rows),
        "attainable_worst": min(num(r, "thickness_attainable") for r in rows),
        "attainable_95": sum(num(r, "thickness_attainable") >= 0.95 for r in rows),
        "shortfall_median": statistics.median(num(r, "thickness_attainable") - num(r, "thickness_within") for r in rows),
        "shortfall_worst": max(num(r, "thickness_attainable") - num(r, "thickness_within") for r in rows),
        "spike_worst": max(num(r, "spike") for r in rows),
        "spikes_over_3": sum(num(r, "spike") > 3.0 for r in rows),
        "off_worst": max(num(r, "spike_off_bridge") for r in rows),
        "off_over_3": sum(num(r, "spike_off_bridge") > 3.0 for r in rows),
        "widened": sum(num(r, "bridge_widened_mm2") > 0 for r in rows),
        "covered_worst": min(num(r, "crest_coverage") for r in rows),
        "covered_median": statistics.median(num(r, "crest_coverage") for r in rows),
        # From stop 45: the crest line itself, tuberosity to tuberosity.
        "crest_median": statistics.median(num(r, "crest_line_coverage") for r in rows) if all("crest_line_coverage" in r for r in rows) else None,
        "crest_worst": min(num(r, "crest_line_coverage") for r in rows) if all("crest_line_coverage" in r for r in rows) else None,
        "crest_95": sum(num(r, "crest_line_coverage") >= 0.95 for r in rows) if all("crest_line_coverage" in r for r in rows) else None,
        "seconds_median": statistics.median(num(r, "seconds") for r in rows),
        # Older files have no holes column.
        "holed": sum(int(r["holes"]) > 0 for r in rows) if all("holes" in r for r in rows) else None,
        # From stop 43: volumes whose folds beside the bridge were spanned, for fewer holes.
        "spanned": sum(int(r["spanned"]) for r in rows) if all("spanned" in r for r in rows) else None,
        # From stop 44: volumes whose folds beside the holes left were spanned too.
        "spanned_holes": sum(int(r["spanned_beside_holes"]) for r in rows) if all("spanned_beside_holes" in r for r in rows) else None,
    }


def line(label, s):
    volume = s['volume'] if s['for_thickness'] is None else f"{s['volume']} ({s['for_thickness']} for the thickness)"
    return (f"| {label} | {s['scans']} | {s['printable']} | {volume} | {100 * s['within_median']:.1f}% "
            f"({100 * s['within_worst']:.1f}%) | {s['within_95']} | {100 * s['attainable_median']:.1f}% ({100 * s['attainable_worst']:.1f}%) | "
            f"{s['attainable_95']} | {100 * s['shortfall_median']:.1f} ({100 * s['shortfall_worst']:.1f}) | "
            f"{s['ridge_worst']:.3f} | {s['depth_worst']:.3f} | "
            f"{s['spike_worst']:.2f} ({s['spikes_over_3']}) | {s['off_worst']:.2f} ({s['off_over_3']}) | {s['widened']} | "
            f"{100 * s['covered_median']:.1f}% ({100 * s['covered_worst']:.1f}%) | {crest(s)} | "
            f"{holes(s)} | {s['seconds_median']:.1f} |")


def crest(s):
    if s['crest_median'] is None:
        return '–'
    return f"{100 * s['crest_median']:.1f}% ({100 * s['crest_worst']:.1f}%), {s['crest_95']} ≥ 95%"


def holes(s):
    if s['holed'] is None:
        return '–'
    if s['spanned'] is None:
        return s['holed']
    if s['spanned_holes'] is None:
        return f"{s['holed']} ({s['spanned']} spanned)"
    return f"{s['holed']} ({s['spanned']} spanned beside the bridge, {s['spanned_holes']} beside holes)"


HEADER = ("| {} | scans | printable | made as a volume | thickness within ±10%: median (worst) | scans ≥ 95% | "
          "attainable: median (worst) | scans attainable ≥ 95% | short of attainable, points: median (worst) | "
          "ridge fit median, worst (mm) | p99 depth in tissue, worst (mm) | spike off the template's cleft, worst (mm) (scans over 3 mm) | "
          "stand-off off the plate's bridge, worst (mm) (scans over 3 mm) | scans with a widened bridge | "
          "ridge covered: median (worst) | crest line covered: median (worst), scans ≥ 95% | "
          "plates with a hole through them (volumes spanned) | seconds, median |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def main(paths):
    rows = load(paths)
    families = sorted({r["family"] for r in rows})
    print(HEADER.format("family"))
    for family in families:
        print(line(family, summary([r for r in rows if r["family"] == family])))
    for family in families:
        print(f"\n### {family}\n")
        print(HEADER.format("type, style"))
        mine = [r for r in rows if r["family"] == family]
        for key in sorted({(r["type"], r["style"]) for r in mine}):
            print(line(f"{key[0]}, {key[1]}", summary([r for r in mine if (r["type"], r["style"]) == key])))
    print("\n### Worst scans\n")
    print("| measure | family | type | style | seed | value |\n|---|---|---|---|---|---|")
    for measure, key, worst_first in (("thickness within ±10%", "thickness_within", False),
                                      ("attainable thickness within ±10%", "thickness_attainable", False),
                                      ("spike (mm)", "spike", True), ("stand-off off the bridge (mm)", "spike_off_bridge", True),
                                      ("p99 depth (mm)", "penetration_p99", True), ("ridge fit median (mm)", "ridge_median", True),
                                      ("ridge covered", "crest_coverage", False),
                                      ("crest line covered", "crest_line_coverage", False)):
        if not all(key in r for r in rows):
            continue
        for r in sorted(rows, key=lambda r: num(r, key), reverse=worst_first)[:3]:
            print(f"| {measure} | {r['family']} | {r['type']} | {r['style']} | {r['seed']} | {num(r, key):.3f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
