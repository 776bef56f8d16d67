import re, sys, statistics as st, collections
rows = collections.defaultdict(list)
for line in open(sys.argv[1]):
    m = re.search(r"N=(\d+) wait=(\S+) .*extra=\[(.*?)\].*load=([\d.]+).*rounds_per_sec=([\d.]+) cpu_us_per_round=([\d.]+)", line)
    if m:
        rows[(int(m[1]), m[3], m[2])].append((float(m[5]), float(m[6]), float(m[4])))
for k in sorted(rows):
    v = rows[k]
    rps = sorted(x[0] for x in v); cpu = sorted(x[1] for x in v); load = [x[2] for x in v]
    print(f"N={k[0]:<3} extra=[{k[1]}] {k[2]:<14} median_rps={st.median(rps):>10.0f} min={rps[0]:>9.0f} max={rps[-1]:>9.0f}  cpu_us/round={st.median(cpu):>8.1f}  load={min(load):.1f}-{max(load):.1f} n={len(v)}")
