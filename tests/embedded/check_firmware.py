#!/usr/bin/env python3
"""Cross-builds tests/embedded/firmware_step.cpp for a Cortex-M4F and checks
the linked image, as a flight-controller build would see it.

Fails (exit 1) when malloc/free, printf or the C++ exception runtime is linked,
or when any soft-double routine (__aeabi_d*, float<->double and integer<->double
conversions) or int64<->float conversion (__aeabi_l2f, __aeabi_f2lz, ...) is
linked or called: the flight path is float on an FPU that has single precision
only, and its mass estimator runs on integer microseconds
(payload::MicrosecondTime), so nothing is exempt. Prints text/data/bss and,
from GCC's -fcallgraph-info, the worst stack depth from each entry point.
Exit 77 (CTest SKIP) when arm-none-eabi-g++ is not installed (Debian:
gcc-arm-none-eabi, libnewlib-arm-none-eabi, libstdc++-arm-none-eabi-dev;
.ci/deps installs them).
"""
import argparse
import os
import re
import shutil
import subprocess
import sys

CPU = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"]
# A flight stack's C++ flags: no exceptions or RTTI, no thread-safe static
# guards (they pull __cxa_guard_*), sections for --gc-sections, NDEBUG (Eigen's
# asserts would link printf and abort), and a PX4-like warning set as errors.
CXXFLAGS = ["-Os", "-std=c++17", "-DNDEBUG", "-fno-exceptions", "-fno-rtti", "-fno-threadsafe-statics",
            "-ffunction-sections", "-fdata-sections", "-fno-common", "-Wall", "-Wextra", "-Wshadow",
            "-Wfloat-equal", "-Wdouble-promotion", "-Wcast-align", "-Wlogical-op", "-Wpointer-arith",
            "-Wformat-security", "-Winit-self", "-Wuninitialized", "-Werror", "-fcallgraph-info=su"]
ENTRIES = ["pvcoat_fw_configure", "pvcoat_fw_step", "pvcoat_fw_fit_plane"]
FORBIDDEN = re.compile(r"^(malloc|_malloc_r|free|_free_r|calloc|realloc|.*printf.*|puts|__cxa_.*|_Unwind_.*|"
                       r"__gxx_personality.*|abort|__assert.*|_Znw.*|_Zdl.*|_Zna.*|_Zda.*)$")
# Library arithmetic the FPU would do in hardware if the code stayed in float
# and int32: soft-double, and int64<->float conversions (a microsecond stamp
# converted whole instead of as a narrowed difference, payload/time_base.hpp).
SOFT_DOUBLE = re.compile(r"__aeabi_(d[a-z]+|f2d|i2d|ui2d|l2d|ul2d|d2f|d2iz|d2uiz|d2lz|d2ulz|l2f|ul2f|f2lz|f2ulz)\b")


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw).stdout


def worst_stack(ci_path):
    nodes, edges = {}, {}
    text = open(ci_path).read()
    for m in re.finditer(r'node: \{ title: "([^"]+)" label: "([^"]*)"', text):
        title, label = m.group(1), m.group(2)
        s = re.search(r"(\d+) bytes \((\w+)", label)
        nodes[title] = (int(s.group(1)) if s else 0, s.group(2) if s else "unknown",
                        label.split("\\n")[0])
    for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
        edges.setdefault(m.group(1), []).append(m.group(2))
    memo, notes = {}, set()

    def depth(n, path):
        if n in path:
            notes.add("recursion through " + nodes.get(n, (0, "", n))[2])
            return 0
        if n in memo:
            return memo[n]
        own, kind, _ = nodes.get(n, (0, "external", n))
        if kind != "static":
            # libm / libgcc routines and constructor aliases: the compiler
            # states no frame for them; they are leaves of a few words each.
            name = nodes[n][2] if n in nodes else n
            notes.add(re.sub(r"^.*(__builtin_|__aeabi_)(\w+).*$", r"\2", name))
        d = own + max((depth(c, path | {n}) for c in edges.get(n, [])), default=0)
        memo[n] = d
        return d

    result = {}
    for e in ENTRIES:
        key = next((t for t in nodes if t == e or t.endswith(":" + e)), None)
        result[e] = depth(key, frozenset()) if key else None
    return result, sorted(notes)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source", required=True)
    ap.add_argument("--include", action="append", default=[], help="pvcoat's include directory")
    ap.add_argument("--system-include", action="append", default=[], help="Eigen's include directory")
    ap.add_argument("--work", required=True, help="scratch folder for the objects")
    a = ap.parse_args()
    cxx = shutil.which("arm-none-eabi-g++")
    if cxx is None:
        print("arm-none-eabi-g++ not found: skipped (install gcc-arm-none-eabi libnewlib-arm-none-eabi "
              "libstdc++-arm-none-eabi-dev)")
        return 77
    tool = cxx[: -len("g++")]
    os.makedirs(a.work, exist_ok=True)
    obj = os.path.join(a.work, "firmware_step.o")
    elf = os.path.join(a.work, "firmware_step.elf")
    # CMake passes include lists joined with "|".
    def split(v):
        return [d for x in v for d in x.split("|") if d]
    inc = [f"-I{d}" for d in split(a.include)] + [x for d in split(a.system_include) for x in ("-isystem", d)]
    try:
        run([cxx, *CPU, *CXXFLAGS, *inc, "-c", a.source, "-o", obj], cwd=a.work)
        # No start files: the image holds only what the entry points reach.
        run([tool + "gcc", *CPU, "-nostartfiles", "--specs=nosys.specs", "-Wl,--gc-sections",
             "-Wl,-e,pvcoat_fw_entry", obj, "-lm", "-o", elf], cwd=a.work)
    except subprocess.CalledProcessError as e:
        print(e.stdout, e.stderr, sep="\n")
        print("FAIL: the flight path does not build for Cortex-M4F")
        return 1
    print(run([tool + "g++", "--version"]).splitlines()[0])
    size = run([tool + "size", elf]).splitlines()[1].split()
    print(f"image: text {size[0]} B, data {size[1]} B, bss {size[2]} B")
    syms = [ln.split()[-1] for ln in run([tool + "nm", elf]).splitlines() if ln.strip()]
    bad = sorted(s for s in syms if FORBIDDEN.match(s))
    callers = {}
    fn = None
    for ln in run([tool + "objdump", "-d", "-C", elf]).splitlines():
        m = re.match(r"^[0-9a-f]+ <(.*)>:$", ln)
        if m:
            fn = m.group(1)
        elif fn and SOFT_DOUBLE.search(ln) and not SOFT_DOUBLE.match(fn):
            callers[fn] = callers.get(fn, 0) + 1
    stack, notes = worst_stack(os.path.join(a.work, "firmware_step.ci"))
    for e, d in stack.items():
        print(f"worst stack from {e}: {d} B" if d is not None else f"{e}: not in the call graph")
    print(f"  not counted, no frame size stated ({len(notes)}):",
          " ".join(n for n in notes if len(n) < 12), "and constructor aliases")
    for f, k in sorted(callers.items()):
        print(f"soft-double / int64-float: {k} call(s) in {f[:140]}")
    linked = sorted(s for s in syms if SOFT_DOUBLE.fullmatch(s))
    ok = True
    if bad:
        print("FAIL: linked symbols a flight controller must not need:", ", ".join(bad))
        ok = False
    if callers or linked:
        print("FAIL: soft-double / int64-float library arithmetic in the flight path:",
              "; ".join([*linked, *(f[:140] for f in sorted(callers))]))
        ok = False
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
