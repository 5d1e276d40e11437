"""Per-seed goal table of a real-loop study (results/FINDINGS.md, "Third round",
"Fourth round"): the study's study.csv (deployment, ideal loop) and extra/*.json
(latency, sensor noise; tools/real-loop/extra.sh), beside the cascade's.
Run from the repository root after `study summarize` and extra.sh:
    python3 tools/real-loop/table.py results/studies/real-loop-4"""
import csv, json, os, statistics as st, sys

S = sys.argv[1] if len(sys.argv) > 1 else sys.exit("usage: table.py STUDY_DIR")
rows = list(csv.DictReader(open(f"{S}/study.csv")))


def j(name):
    p = f"{S}/extra/{name}.json"
    return json.load(open(p)) if os.path.exists(p) else None


def f(x, spec="{:.2f}"):
    return "–" if x in (None, "") else spec.format(float(x))


casc_l, casc_n, casc_d = j("cascade-latency"), j("cascade-sensor-noise"), j("cascade-deployment")


def worst(values, ref):
    """The largest value as a multiple of the cascade's (the goals: <= 2x)."""
    return f"{max(values) / ref:.2f}x the cascade's" if ref and values else "–"

for v in sorted({r["variant"] for r in rows if r["variant"] != "cascade"}):
    rs = [r for r in rows if r["variant"] == v and r["status"] == "complete"]
    if not rs:
        continue
    print(f"## {v} ({len(rs)} seeds: {', '.join(r['seed'] for r in rs)})")
    dep = [float(r["deployment_settling_median"]) for r in rs]
    ide = [float(r["mc_settling_median"]) for r in rs]
    print("deployment success  |", ", ".join(f(100 * float(r["deployment_success"]), "{:.1f}") for r in rs), "%")
    print("deployment median   |", ", ".join(f(x) for x in dep), f"s (median {st.median(dep):.2f})")
    print("deployment |u|      |", ", ".join(f(r["deployment_u_mean_abs"], "{:.3f}") for r in rs))
    print("deployment TV(u)    |", ", ".join(f(r["deployment_u_tv"], "{:.1f}") for r in rs), "/s")
    noise, lat = [], []
    for r in rs:
        n, l = j(f"{v}-seed{r['seed']}-sensor-noise"), j(f"{v}-seed{r['seed']}-latency")
        noise.append("–" if n is None else f"{n['u_mean_abs_mean']:.3f}/{n['u_tv_mean']:.1f}")
        lat.append("–" if l is None else "/".join(f"{100 * g['success_rate']:.0f}" for g in l["groups"]))
    print("noise |u| / TV      |", ", ".join(noise))
    if casc_d and casc_n:
        du = [float(r["deployment_u_mean_abs"]) for r in rs]
        dt = [float(r["deployment_u_tv"]) for r in rs]
        nu = [float(x.split("/")[0]) for x in noise if x != "–"]
        nt = [float(x.split("/")[1]) for x in noise if x != "–"]
        print("worst vs cascade    | deployment |u|", worst(du, casc_d["u_mean_abs_mean"]),
              "TV", worst(dt, casc_d["u_tv_mean"]), "; noise |u|", worst(nu, casc_n["u_mean_abs_mean"]),
              "TV", worst(nt, casc_n["u_tv_mean"]))
        print("deployment speed    |", f"median of medians {st.median(dep):.2f} s = "
              f"{st.median(dep) / casc_d['settling_time_median']:.2f}x the cascade's {casc_d['settling_time_median']:.2f} s")
    print("latency 0-40 ms %   |", ", ".join(lat))
    print("ideal median        |", ", ".join(f(x) for x in ide), f"s (median {st.median(ide):.2f})")
if casc_n:
    print(f"cascade: noise |u| {casc_n['u_mean_abs_mean']:.3f} TV {casc_n['u_tv_mean']:.1f}; latency",
          "/".join(f"{100 * g['success_rate']:.0f}" for g in casc_l["groups"]))
