"""Per-instruction counts of one function from a callgrind profile, grouped into straight runs of instructions
executed equally often (basic blocks, near enough), for comparing what two ray kernels do per ray.

    python3 benches/callgrind/blocks.py OUT BINARY FUNCTION [--per N] [--min F] [--node-test]
    python3 benches/callgrind/blocks.py --callee OUT NAME

OUT is a profile written with `valgrind --tool=callgrind --dump-instr=yes [--cache-sim=yes --branch-sim=yes]`;
BINARY the executable or library the function is in (disassembled with objdump); FUNCTION a substring of the
function's name as callgrind gives it (for a stripped library, its address as callgrind names it, e.g.
`0x00000000016dc7b0`). Prints the profile's totals (everything collected: the function and its callees) divided
by N (rays, say), then the function's own blocks costing at least F instructions per N (default 4). With
`--node-test`, also the execution count of the most executed 8-wide integer maximum (`vpmaxsd` on ymm
registers), over N: the wide-node tests of raylab's and Embree's AVX2 traversals both take their entry distance
with it, so this counts the nodes a ray visits in a binary without symbols. `--callee` prints the name of the
first function that the function NAME calls (how an entry point of a stripped library leads to its kernel).
"""

import argparse
import re
import subprocess
import sys


def function_events(path, pattern):
    """The events of every instruction of the function whose name contains `pattern`: {address: [counts]}."""
    with open(path) as f:
        lines = f.read().split("\n")
    names = next((l.split(":", 1)[1].split() for l in lines if l.startswith("events:")), None)
    if names is None:
        sys.exit(f"blocks.py: {path} is not a callgrind profile")
    ids = {m.group(1) for l in lines if pattern in l for m in [re.search(r"\((\d+)\)", l)] if m}
    if not ids:
        sys.exit(f"blocks.py: no function matching {pattern!r} in {path}")
    events, address, inside, after_call = {}, 0, False, False
    for line in lines:
        if line.startswith("fn="):
            m = re.match(r"fn=\((\d+)\)", line)
            inside = bool(m) and m.group(1) in ids
            continue
        if not inside:
            continue
        if line.startswith("calls="):
            # The next cost line is the call's inclusive cost, not the instruction's own.
            after_call = True
            continue
        fields = line.split()
        if not fields or "=" in fields[0]:
            continue
        a = fields[0]
        if a.startswith("0x"):
            address = int(a, 16)
        elif a[0] in "+-" and a[1:].isdigit():
            address += int(a)
        elif a != "*":
            continue
        if after_call:
            after_call = False
            continue
        counts = [int(x) for x in fields[2:]] + [0] * (len(names) - len(fields[2:]))
        old = events.get(address, [0] * len(names))
        events[address] = [x + y for x, y in zip(old, counts)]
    return names, events


def callee(path, caller):
    """The name of the first function that the function named exactly `caller` calls in the profile."""
    with open(path) as f:
        lines = f.read().split("\n")
    named = {m.group(1): m.group(2) for l in lines for m in [re.match(r"c?fn=\((\d+)\) (.+)$", l)] if m}
    ids = [i for i, n in named.items() if n == caller]
    if not ids:
        sys.exit(f"blocks.py: no function named {caller!r} in {path}")
    inside = False
    for line in lines:
        if line.startswith("fn="):
            inside = line.startswith(f"fn=({ids[0]})")
        elif inside and line.startswith("cfn="):
            return named[re.match(r"cfn=\((\d+)\)", line).group(1)]
    sys.exit(f"blocks.py: {caller} calls nothing in {path}")


def disassembly(binary, start, stop):
    """{address: instruction text} of `binary` between `start` and `stop`."""
    out = subprocess.run(["objdump", "-d", "--no-show-raw-insn", f"--start-address={start:#x}",
                          f"--stop-address={stop:#x}", binary], capture_output=True, text=True, check=True).stdout
    code = {}
    for line in out.split("\n"):
        m = re.match(r"^\s*([0-9a-f]+):\s+(.*)$", line)
        if m:
            code[int(m.group(1), 16)] = m.group(2).strip()
    return code


def main():
    if sys.argv[1:2] == ["--callee"]:
        # `blocks.py --callee OUT NAME`: the first function NAME calls (Embree's entry points call the kernel).
        print(callee(sys.argv[2], sys.argv[3]))
        return
    ap = argparse.ArgumentParser()
    ap.add_argument("profile")
    ap.add_argument("binary")
    ap.add_argument("function")
    ap.add_argument("--per", type=float, default=1.0)
    ap.add_argument("--min", type=float, default=4.0)
    ap.add_argument("--node-test", action="store_true")
    a = ap.parse_args()
    names, events = function_events(a.profile, a.function)
    code = disassembly(a.binary, min(events), max(events) + 16)
    # The whole collection's totals (the function and what it calls), then the function's own blocks.
    with open(a.profile) as f:
        summary = next(l for l in f if l.startswith(("summary:", "totals:"))).split()[1:]
    print(f"per {a.per:g}:", "  ".join(f"{n} {int(t) / a.per:.2f}" for n, t in zip(names, summary)))
    blocks = []
    for address in sorted(events):
        n = events[address][0]
        if blocks and blocks[-1][0] == n and address - blocks[-1][2] < 16:
            blocks[-1][2] = address
            blocks[-1][3].append(code.get(address, "?"))
        else:
            blocks.append([n, address, address, [code.get(address, "?")]])
    for n, first, _, text in blocks:
        if n * len(text) / a.per >= a.min:
            print(f"{n:>10} x{len(text):>3} = {n * len(text) / a.per:8.1f}  {first:x}: {' ; '.join(text)[:160]}")
    if a.node_test:
        tests = [events[x][0] for x, t in code.items() if x in events and re.match(r"vpmaxsd .*%ymm", t)]
        print(f"node tests: {max(tests, default=0) / a.per:.2f}")


if __name__ == "__main__":
    main()
