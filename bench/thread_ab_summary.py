"""Summary of bench/thread_ab.sh output: per state and binary, the 1 -> 2 thread speed-up as the
median of the rounds and as best 1-thread over best 2-thread time, and per phase (medians)."""
import collections
import statistics as st
import sys

d = collections.defaultdict(list)
for line in open(sys.argv[1]):
    f = line.split()
    if len(f) < 10:
        continue
    _, state, which, threads, *v = f
    d[(state, which, int(threads))].append([float(x) for x in v[:6]])
names = ["total", "neighbour", "bonded", "wca", "wall", "integrate"]
states = sorted({k[0] for k in d}, key=lambda s: (s != "flat", s))
for state in states:
    for which in ["OLD", "NEW"]:
        one, two = d[(state, which, 1)], d[(state, which, 2)]
        if not one or not two:
            continue
        m1 = [st.median(x[k] for x in one) for k in range(6)]
        m2 = [st.median(x[k] for x in two) for k in range(6)]
        rounds = " ".join("%.2f" % (a[0] / b[0]) for a, b in zip(one, two))
        best = min(x[0] for x in one) / min(x[0] for x in two)
        print(f"{state} {which}: 1 thread {m1[0]:.3e}, 2 threads {m2[0]:.3e} s/bead-step (medians); "
              f"speed-up median {m1[0] / m2[0]:.2f}, best/best {best:.2f}; rounds {rounds}")
        print("    phases:", " ".join(f"{n} {a / b:.2f}" for n, a, b in zip(names[1:], m1[1:], m2[1:])))
