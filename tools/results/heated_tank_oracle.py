"""An oracle reference for tasks/heated-tank.json (docs/tasks.md, "Commands
in flight"): a law that knows every drawn parameter applies full power (or
none, when the tank must cool) until a switch time, then the exact holding
power UA (T_ref - T_amb); the best switch time per start, searched on a 1 s
grid. The plant is tools/pythonfmu/HeatedTank.py's equations (RK4, 4
sub-steps, the 3 s delay as a 3-step queue), the starts and parameters are
drawn as the task draws them (300 starts, random.Random(1)), and t_s and the
band are the task's (band max(2 % |e(0)|, 0.5 K), 240 s). Not a lower bound:
a two-phase law with perfect knowledge, what a learned law could approach.

    python3 tools/results/heated_tank_oracle.py   # prints median, p95, success
"""
import random, math
def sim(T0, Tr, C, UA, Tamb, ts, steps=240, dt=1.0, delay=3, Ch=200.0, kh=50.0, Qmax=3000.0):
    Qss = UA*(Tr-Tamb)
    # element at steady state: T_h = Tr + Qss/kh
    T=Th=T0; q_hist=[0.0]*delay; e=[]
    first = Qmax if Tr>T0 else 0.0
    for k in range(steps):
        cmd = first if k*dt < ts else min(max(Qss,0),Qmax)
        q_hist.append(cmd); q=q_hist.pop(0)
        h=dt/4
        for _ in range(4):
            def f(T,Th):
                fl=kh*(Th-T); return (fl-UA*(T-Tamb))/C,(q-fl)/Ch
            a1,b1=f(T,Th); a2,b2=f(T+.5*h*a1,Th+.5*h*b1); a3,b3=f(T+.5*h*a2,Th+.5*h*b2); a4,b4=f(T+h*a3,Th+h*b3)
            T+=h/6*(a1+2*a2+2*a3+a4); Th+=h/6*(b1+2*b2+2*b3+b4)
        e.append(abs(T-Tr))
    band=max(0.02*abs(T0-Tr),0.5)
    last=None
    for k in range(len(e)-1,-1,-1):
        if e[k]>band: last=k; break
    if last is None: return 1.0
    if last+2>=len(e): return math.inf
    return (last+2)*dt
rng=random.Random(1)
ts_all=[]
for i in range(300):
    T0=rng.uniform(293.15,353.15); Tr=rng.uniform(313.15,353.15)
    C=2000*rng.uniform(0.8,1.25); UA=20*rng.uniform(0.7,1.3); Tamb=rng.uniform(283.15,303.15)
    best=min(sim(T0,Tr,C,UA,Tamb,ts) for ts in range(0,200,1))
    ts_all.append(best)
ts_all.sort()
n=len(ts_all)
print("median", ts_all[n//2], "p95", ts_all[int(.95*n)], "success<=150", sum(t<=150 for t in ts_all)/n)
