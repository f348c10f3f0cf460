#!/usr/bin/env python3
"""Instruction budgets: runs each case of pvcoat_budget under callgrind and
compares instructions per call with the committed baseline (budgets.txt).

Fails (exit 1) when a case costs more than 10 % above its baseline. The counts
belong to one compiler and flag set (the baseline's `compiler:` line); with
another compiler the figures are printed and the test reports SKIP (77), as a
comparison across compilers would mean nothing. Goals (the issue's targets)
are printed as met / missed and never fail the check: a missed goal is work
to do, a regression is a bug.
"""
import argparse
import os
import re
import subprocess
import sys

TOLERANCE = 0.10


def read_budgets(path):
    compiler, rows = None, []
    for ln in open(path):
        ln = ln.strip()
        m = re.match(r"#\s*compiler:\s*(.*)$", ln)
        if m:
            compiler = m.group(1).strip()
            continue
        if not ln or ln.startswith("#"):
            continue
        name, calls, base, goal = ln.split()
        rows.append((name, int(calls), float(base), None if goal == "-" else float(goal)))
    return compiler, rows


def write_baseline(path, compiler, measured):
    lines = []
    for ln in open(path):
        parts = ln.split()
        if ln.lstrip().startswith("# compiler:"):
            ln = f"# compiler: {compiler}\n"
        elif parts and not ln.startswith("#") and parts[0] in measured:
            ln = f"{parts[0]:21} {parts[1]:6} {measured[parts[0]]:<22.0f} {parts[3]}\n"
        lines.append(ln)
    open(path, "w").write("".join(lines))


def measure(valgrind, program, name, calls, work):
    out = os.path.join(work, f"callgrind.{name}.out")
    subprocess.run([valgrind, "--tool=callgrind", "--instr-atstart=no", "--toggle-collect=*pvcoat_budget_measure*",
                    f"--callgrind-out-file={out}", program, name, str(calls)],
                   check=True, capture_output=True, text=True)
    for ln in open(out):
        if ln.startswith("totals:"):
            return int(ln.split()[1]) / calls
    raise RuntimeError(f"no totals in {out}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--valgrind", required=True)
    ap.add_argument("--program", required=True)
    ap.add_argument("--budgets", required=True)
    ap.add_argument("--compiler", required=True, help="compiler id, version and release flags of this build")
    ap.add_argument("--work", required=True)
    ap.add_argument("--write", action="store_true", help="rewrite the baseline column with this build's counts")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    compiler, rows = read_budgets(a.budgets)
    same = " ".join(a.compiler.split()) == " ".join((compiler or "").split())
    print(f"this build: {a.compiler}; baseline: {compiler}")
    failed, measured, not_run = [], {}, False
    print(f"{'case':22} {'instr/call':>12} {'baseline':>10} {'change':>8}  goal")
    for name, calls, base, goal in rows:
        try:
            got = measure(a.valgrind, a.program, name, calls, a.work)
        except (subprocess.CalledProcessError, RuntimeError) as e:
            print(f"{name}: did not run: {e}")
            failed.append(name)
            not_run = True
            continue
        measured[name] = got
        change = got / base - 1.0
        g = "-" if goal is None else f"{goal:.0f} {'met' if got <= goal else 'MISSED'}"
        print(f"{name:22} {got:12.0f} {base:10.0f} {change:+8.1%}  {g}")
        if same and change > TOLERANCE:
            failed.append(name)
    if a.write and not not_run:
        write_baseline(a.budgets, a.compiler, measured)
        print(f"baseline rewritten: {a.budgets}")
        return 0
    if failed:
        print("FAIL: more than +10 % over the baseline (or did not run):", ", ".join(failed))
        return 1
    if not same:
        print("SKIP: another compiler than the baseline's; figures above for information")
        return 77
    print("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
