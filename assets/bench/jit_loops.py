#!/usr/bin/env python3
"""Fold perf samples of lavapipe's JIT code into the loops of its hottest function (jit_loops.sh).

    python3 assets/bench/jit_loops.py DIR     # DIR: maps.txt, dis_*.txt, ips.txt from jit_loops.sh

Each JIT mapping is disassembled; the samples are counted per instruction; the mapping and, within it,
the function (code between `ret`s) with the most samples is the kernel. Its loops are the ranges of its
back edges (a jump to a lower address), nested by containment. Printed in address order, which is the
order of the kernel's source: straight-line code between loops, and each loop with its share of all
samples (its body, inner loops included) and its instruction count.
"""
import collections
import re
import sys

MIN_SHARE = 0.1  # percent: smaller pieces (the per-lane loops of atomics, say) are left out


def read_disassembly(path, end):
    # gdb's `x/Ni` runs past the mapping's end (N is a guess from its size): keep what lies inside, so
    # the samples of a neighbouring mapping (Mesa 25's texel-fetch helper) are not counted here.
    ins = []
    for line in open(path):
        m = re.match(r"\s*0x([0-9a-f]+):\s*(\S+)\s*(.*)", line)
        if m and int(m.group(1), 16) < end:
            ins.append((int(m.group(1), 16), m.group(2), m.group(3)))
    return ins


def main():
    d = sys.argv[1]
    maps = [l.split()[0] for l in open(f"{d}/maps.txt") if l.strip()]
    ips = [int(l, 16) for l in open(f"{d}/ips.txt") if l.strip()]
    segs = [(int(r.split("-")[0], 16), int(r.split("-")[1], 16)) for r in maps]
    per_seg = collections.Counter()
    for ip in ips:
        for a, b in segs:
            if a <= ip < b:
                per_seg[a] += 1
                break
    if not per_seg:
        sys.exit("jit_loops: no sample fell in the JIT code")
    base = per_seg.most_common(1)[0][0]
    ins = read_disassembly(f"{d}/dis_0x{base:x}.txt", dict(segs)[base])
    hits = collections.Counter(ip for ip in ips if ins and ins[0][0] <= ip <= ins[-1][0])
    total = len(ips)
    in_jit = sum(per_seg.values())

    # Functions: runs of instructions ending at a `ret`; the kernel is the one with the most samples.
    funcs, start = [], 0
    for i, (_, op, _) in enumerate(ins):
        if op.startswith("ret"):
            funcs.append((start, i + 1))
            start = i + 1
    funcs.append((start, len(ins)))

    def samples(lo, hi):  # instruction indices [lo, hi)
        return sum(hits[ins[k][0]] for k in range(lo, hi))

    fa, fb = max(funcs, key=lambda f: samples(*f))
    index = {ins[k][0]: k for k in range(fa, fb)}

    # Back edges: (target index, index after the jump); one loop per target, its furthest back edge.
    loops = {}
    for k in range(fa, fb):
        _, op, arg = ins[k]
        m = re.search(r"0x([0-9a-f]+)", arg) if op.startswith("j") else None
        if m and int(m.group(1), 16) in index and index[int(m.group(1), 16)] < k:
            t = index[int(m.group(1), 16)]
            loops[t] = max(loops.get(t, 0), k + 1)
    loops = sorted(loops.items(), key=lambda l: (l[0], -l[1]))

    def pct(n):
        return 100.0 * n / total

    big = [l for l in loops if pct(samples(*l)) >= MIN_SHARE]
    crossing = sum(1 for i, (t1, e1) in enumerate(big) for (t2, e2) in big[i + 1:] if t1 < t2 < e1 < e2)

    print(f"samples: {total}, in JIT code {pct(in_jit):.1f} %, in the kernel function {pct(samples(fa, fb)):.1f} %"
          f" ({fb - fa} instructions)")
    others = [(a, n) for a, n in per_seg.most_common() if a != base and pct(n) >= MIN_SHARE]
    for a, n in others:
        print(f"another JIT mapping ({dict(segs)[a] - a} bytes, a helper the kernel calls): {pct(n):.1f} %")
    print(f"{'address':>16}  {'instr':>6}  {'share':>7}  what")

    def listing(lo, hi, depth, inner):
        # inner: loops inside [lo, hi), sorted; the outermost ones at this level are listed, their
        # bodies recursively.
        k = lo
        rest = list(inner)
        while rest:
            t, e = rest.pop(0)
            body = [l for l in rest if l[0] >= t and l[1] <= e]
            rest = [l for l in rest if not (l[0] >= t and l[1] <= e)]
            if samples(k, t) and pct(samples(k, t)) >= MIN_SHARE:
                print(f"{ins[k][0] - ins[fa][0]:#16x}  {t - k:6d}  {pct(samples(k, t)):6.1f} %  {'  ' * depth}straight-line code")
            if pct(samples(t, e)) >= MIN_SHARE:
                print(f"{ins[t][0] - ins[fa][0]:#16x}  {e - t:6d}  {pct(samples(t, e)):6.1f} %  {'  ' * depth}loop"
                      + (f" ({len(body)} inner)" if body else ""))
                if body:
                    listing(t, e, depth + 1, body)
            k = e
        if samples(k, hi) and pct(samples(k, hi)) >= MIN_SHARE:
            print(f"{ins[k][0] - ins[fa][0]:#16x}  {hi - k:6d}  {pct(samples(k, hi)):6.1f} %  {'  ' * depth}straight-line code")

    listing(fa, fb, 0, loops)
    if crossing:
        print(f"note: {crossing} pairs of loops overlap without nesting (code laid out otherwise than Mesa"
              " 22.3's gallivm does, e.g. Mesa 25's): the listing follows address order and may split them")


if __name__ == "__main__":
    main()
