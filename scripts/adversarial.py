#!/usr/bin/env python3
"""Adversarial runs of the shallowbox binary: each case must end cleanly (exit 0 with finite
outputs, or exit 2 with one `error:` line), within a time bound, leave no stray files, and
never replace a device, FIFO, directory or link.

    python3 scripts/adversarial.py target/release/shallowbox [NAME-FILTER]

Devices are only reached through symbolic links in the work directory, so that a binary that
replaces its output by rename replaces the link, never /dev/null itself."""
import os, re, signal, subprocess, sys, shutil, stat, tempfile
B = os.path.abspath(sys.argv[1])
W = os.path.join(tempfile.gettempdir(), f"shallowbox-adversarial-{os.getpid()}")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TIMEOUT = float(os.environ.get("ADV_TIMEOUT", "20"))
only = sys.argv[2] if len(sys.argv) > 2 else None
cases = []
def case(name, args, files=None, expect=None, stdin=None, pipe_head=False, pre=None):
    cases.append(dict(name=name, args=args, files=files or {}, expect=expect, pipe_head=pipe_head, pre=pre))

def rd(p): return open(os.path.join(ROOT, p)).read()
def sub(text, key, val):
    # replace `key = ...` line (first occurrence) in toml text
    pat = re.compile(r"^(%s\s*=\s*).*$" % re.escape(key), re.M)
    if pat.search(text): return pat.sub(lambda m: m.group(1) + val, text, count=1)
    return None

EXT = ["nan", "inf", "-inf", "1e300", "-1e300", "1e-300", "0", "-1", "1e9", "1e20"]
# orbit / classify flags
drv = [("--amp","0.3"),("--omega","8")]
for cmd in ["orbit", "classify"]:
    for flag in ["--amp","--omega","--gamma","--zeta","--beta","--rn","--height","--gravity","--v0-wall","--z0","--v0"]:
        for v in EXT:
            base = {"--amp":"0.3","--omega":"8"}
            if flag in ("--gamma","--zeta"): base = {"--amp":"0.3"}
            extra = []
            if flag == "--beta": extra = ["--profile","parabolic"]
            if flag == "--v0-wall": extra = ["--profile","sawtooth","--gravity","0"]; base = {}
            if cmd == "classify" and flag in ("--z0","--v0"): continue
            a = [cmd] + extra + sum(([k,w] for k,w in base.items()), []) + [flag, v]
            if cmd == "orbit": a += ["--impacts","200"]
            else: a += ["--ics","2"]
            case(f"{cmd} {flag} {v}", a)
    for prof in ["sine","parabolic"]:
        for (x,y) in [("--amp 1e300","--omega 1e300"),("--gamma 1e9","--zeta 1"),("--gamma 1e300","--zeta 1e-300"),("--amp 1e-300","--omega 1e300"),("--amp 1e300","--omega 1e-300"),("--gamma 1e4","--zeta 1e3"),("--amp 100","--omega 1e-3")]:
            a=[cmd,"--profile",prof]+x.split()+y.split()+(["--impacts","200"] if cmd=="orbit" else ["--ics","2"])
            case(f"{cmd} {prof} {x} {y}", a)
    case(f"{cmd} sine v0-wall", [cmd,"--amp","0.3","--omega","8","--v0-wall","2"])
    case(f"{cmd} height 1e300", [cmd,"--amp","0.3","--omega","8","--height","1e300"])
    case(f"{cmd} height 1e6", [cmd,"--amp","0.3","--omega","8","--height","1e6"])
case("orbit big skip", ["orbit","--amp","0.3","--omega","8","--skip","100000000000","--impacts","1"])
case("orbit big impacts gravity0 rn1", ["orbit","--amp","0.3","--omega","8","--gravity","0","--rn","1","--impacts","100000"])
case("orbit v0 1e200", ["orbit","--amp","0.3","--omega","8","--v0","1e200"])
case("orbit v0 1e150", ["orbit","--amp","0.3","--omega","8","--v0","1e150"])
case("orbit sawtooth v0-wall 1e300", ["orbit","--profile","sawtooth","--v0-wall","1e300"])
case("orbit sawtooth v0-wall 1e300 g0", ["orbit","--profile","sawtooth","--v0-wall","1e300","--gravity","0"])
case("orbit gravity 1e300", ["orbit","--amp","0.3","--omega","8","--gravity","1e300"])
case("orbit --out link-to-/dev/full", ["orbit","--amp","0.3","--omega","8","--out","LFULL"], expect="fail")
case("orbit --out dir", ["orbit","--amp","0.3","--omega","8","--out","DIR"], pre="mkdir")
case("orbit --out link-to-/dev/null", ["orbit","--amp","0.3","--omega","8","--out","LNULL"], expect="devnull")
case("orbit --out fifo", ["orbit","--amp","0.3","--omega","8","--out","FIFO"], pre="fifo")
case("orbit --out empty", ["orbit","--amp","0.3","--omega","8","--out",""])
case("orbit --out missing dir", ["orbit","--amp","0.3","--omega","8","--out","nodir/x/o.csv"])
case("orbit | head", ["orbit","--amp","0.3","--omega","8","--impacts","1000000"], pipe_head=True)
case("classify | head", ["classify","--amp","0.3","--omega","8"], pipe_head=True)
case("classify > /dev/full", ["classify","--amp","0.3","--omega","8"], expect="stdout_full")
case("classify json > /dev/full", ["classify","--amp","0.3","--omega","8","--json"], expect="stdout_full")
case("orbit > /dev/full", ["orbit","--amp","0.3","--omega","8"], expect="stdout_full")
case("classify ics huge", ["classify","--amp","0.3","--omega","8","--ics","100000000000"])

# map specs
ms = rd("maps/azeta_small_ci.toml")
ms = sub(ms, "out", '"OUT"')
ms_small = ms.replace("n = 60", "n = 4")
def mapcase(name, text, extra=None):
    case("map "+name, ["map","SPEC","--out","OUT"]+(extra or []), files={"SPEC": text})
mapcase("ok", ms_small)
for key in ["min","max","n","ics","seed","height","rn"]:
    for v in ["nan","inf","-1","0","1e300","1e-300","[]","\"x\"","-1e300"]:
        t = sub(ms_small, key, v)
        if t: mapcase(f"{key}={v}", t)
for k,v in [("ics","100000000")]:
    mapcase(f"{k}={v}", sub(ms_small,k,v))
mapcase("unknown key", ms_small + "\nbogus = 1\n")
mapcase("x n 20000 y n 20000", ms.replace("n = 60","n = 20000"))
mapcase("panels 1000", ms_small + "\n[panels]\nparam = \"beta\"\nvalues = [" + ",".join(["0.5"]*1000) + "]\ncols = 1000\n")
mapcase("panels dup", ms_small.replace('profile = "sine"','profile = "parabolic"') + "\n[panels]\nparam = \"beta\"\nvalues = [0.5, 0.5]\n")
mapcase("panels cols huge", ms_small.replace('profile = "sine"','profile = "parabolic"') + "\n[panels]\nparam = \"beta\"\nvalues = [0.5]\ncols = 100000\n")
mapcase("classify cap huge", ms_small + "\n[classify]\ncap = 100000000000\n")
mapcase("out empty", sub(ms_small, "out", '""'), [])
mapcase("title huge", sub(ms_small, "title", '"' + "x"*100000 + '"'))
mapcase("sine v0_wall", ms_small.replace("[fixed]","[fixed]\nv0_wall = 2.0"))
mapcase("omega range huge", ms_small.replace('param = "zeta"','param = "omega"').replace("max = 5.0","max = 1e300"))
# bifurcation
bf = rd("maps/fig2_right.toml").replace("n = 400","n = 5").replace("ics = 12","ics = 2")
def bcase(name, text): case("bifurcation "+name, ["bifurcation","SPEC","--out","OUT"], files={"SPEC": text})
bcase("ok", bf)
bcase("top_range 3", sub(bf,"top_range","[-32.0, 2.0, 5.0]"))
bcase("top_range empty", sub(bf,"top_range","[]"))
bcase("top_range rev", sub(bf,"top_range","[2.0, -32.0]"))
bcase("top_range nan", sub(bf,"top_range","[nan, 2.0]"))
for key in ["transient","record","ics","min","max","n","amp","omega"]:
    for v in ["nan","inf","-1","0","1e300","1e20"]:
        t = sub(bf,key,v)
        if t: bcase(f"{key}={v}", t)
# trace
tr = rd("maps/fig3_traces.toml")
def tcase(name, text): case("trace "+name, ["trace","SPEC","--out","OUT"], files={"SPEC": text})
tcase("ok", tr)
for key in ["transient","periods","samples","z0","v0","cols","gamma","zeta","height"]:
    for v in ["nan","inf","-1","0","1e300","1e9"]:
        t = sub(tr,key,v)
        if t: tcase(f"{key}={v}", t)
tcase("no cases", tr.split("[[cases]]")[0])
# validate
va = rd("maps/validate_beta_half.toml").replace("n = 190","n = 4").replace("ics = 8","ics = 2")
def vcase(name, text): case("validate "+name, ["validate","SPEC","--out","OUT"], files={"SPEC": text})
vcase("ok", va)
vcase("thresholds empty", sub(va,"thresholds","[]"))
vcase("thresholds nan", sub(va,"thresholds","[nan]"))
vcase("thresholds neg", sub(va,"thresholds","[-1.0]"))
for key in ["transient","record","ics","min","max","n","omega"]:
    for v in ["nan","inf","-1","0","1e300","1e20"]:
        t = sub(va,key,v)
        if t: vcase(f"{key}={v}", t)
# edmd scenes
sc = rd("maps/fig5_beta01.toml")
sc = sub(sc,"periods","2.0"); sc = sub(sc,"warmup","1.0"); sc=sub(sc,"snapshot_every","1"); sc=sub(sc,"xyz_every","1"); sc=sub(sc,"checkpoint_every","1")
sc = sc.replace("n = 410","n = 40").replace("lx = 90.01","lx = 12.0")
def ecase(name, text, extra=None): case("edmd "+name, ["edmd","SPEC","--out","OUT","--quiet"]+(extra or []), files={"SPEC": text})
ecase("ok", sc)
for key in ["lx","ly","height","gravity","beta","omega","amp","n","init_speed","init_spin","rn","rt","mu_s","mu_d","periods","warmup","samples_per_period","strip_width","tc","chatter_window","press_speed","snapshot_every","xyz_every","checkpoint_every"]:
    for v in ["nan","inf","-1","0","1e300","1e10","1e200","1e12","4294967296"]:
        t = sub(sc,key,v)
        if t: ecase(f"{key}={v}", t)
ecase("amp 1e10", sub(sc,"amp","1e10"))
ecase("gamma ok via zeta", sc.replace("omega = 10.0","zeta = 2.9"))
ecase("sine beta", sc.replace('profile = "parabolic"','profile = "sine"'))
ecase("unknown", sc + "\n[bogus]\nx=1\n")
ecase("out is file", sc, None)
# animations, start frames
for v in ["0", "1", "4294967295", "-1", "nan"]:
    ecase(f"animation_every={v}", sc.replace("checkpoint_every = 1", "checkpoint_every = 1\nanimation_every = " + v))
good_frame = "1\nLattice=\"12.0 0.0 0.0 0.0 4.65 0.0 0.0 0.0 2.38\" Properties=species:S:1:pos:R:3:velo:R:3:omega:R:3:radius:R:1\nG 1 1 0.2 0 0 0 0 0 0 0.5\n"
frames = {
    "empty": "", "binary": "\x00\xff\x01" * 50, "count huge": "99999999999999999999\n",
    "count neg": "-3\n", "one grain for forty": good_frame,
    "nan": good_frame.replace("G 1 1 0.2", "G nan 1 0.2"), "no properties": "1\nLattice=\"12 0 0 0 4.65 0 0 0 2\"\nG 1 1 0 0 0 0 0 0 0 0.5\n",
    "lattice words": "1\nLattice=\"a b c\" Properties=pos:R:3:velo:R:3:omega:R:3\n1 1 0 0 0 0 0 0 0\n",
    "properties odd": "1\nLattice=\"12 0 0 0 4.65 0 0 0 2\" Properties=pos:R\n1 1 0\n",
}
for name, body in frames.items():
    case("edmd from " + name, ["edmd", "SPEC", "--out", "OUT", "--quiet"],
         files={"SPEC": sc.replace("seed = 1", "seed = 1\nfrom = \"frame.xyz\""), "frame.xyz": body})
ecase("from missing file", sc.replace("seed = 1", "seed = 1\nfrom = \"nope.xyz\""))
ecase("from empty path", sc.replace("seed = 1", "seed = 1\nfrom = \"\""))
ecase("from a number", sc.replace("seed = 1", "seed = 1\nfrom = 3"))
# sweep
sw = rd("maps/sweep_fig6.toml")
sw = sub(sw,"out",'"OUT"'); sw = sub(sw,"periods","2.0"); sw = sub(sw,"warmup","1.0")
sw = sw.replace("min = 0.08\nmax = 0.92\nn = 13","values = [0.3, 0.5]").replace("min = 0.4\nmax = 1.2\nn = 17","min = 0.2\nmax = 0.2\nn = 1")
sw = sw.replace("only = [0.22, 0.5, 0.78]", "only = [0.3, 0.5]")
sw = sub(sw, "max_periods", "4.0")
sw = re.sub(r'file = "results/sweeps/', 'file = "FIGDIR/', sw)
def scase(name, text, extra=None): case("sweep "+name, ["sweep","SPEC"]+(extra or []), files={"SPEC": text})
scase("ok", sw)
scase("zmin>zmax", sub(sw,"zmin","2.0"))
scase("ymin>ymax", sub(sw,"ymin","2.0"))
scase("dup values", sw.replace("values = [0.3, 0.5]","values = [0.5, 0.5]"))
scase("values empty", sw.replace("values = [0.3, 0.5]","values = []"))
scase("values nan", sw.replace("values = [0.3, 0.5]","values = [nan]"))
scase("blocks 0", sub(sw,"blocks","0"))
scase("blocks huge", sub(sw,"blocks","100000000"))
scase("max events 0", sub(sw,"max_events_per_point","0"))
for v in ["nan", "inf", "-1", "0", "1e300"]:
    scase(f"max_periods={v}", sub(sw, "max_periods", v))
for v in ["0", "-1", "1e12", "nan"]:
    scase(f"random_samples={v}", sw.replace("blocks = 10", "blocks = 10\nrandom_samples = " + v))
scase("replica bad", sw + "\n[[axis]]\nkey = \"replica\"\nvalues = [0.5, -1]\n")
scase("replica ok", sw + "\n[[axis]]\nkey = \"replica\"\nvalues = [0, 1]\n")
scase("trace points out", sw + "\n[trace]\ndir = \"FIGDIR/tr\"\npoints = [99]\n")
scase("z2 no column", sw.replace('z2 = "c"', 'z2 = "nope"'))
scase("z2min>z2max", sw.replace("z2min = 0.0", "z2min = 2.0"))
scase("y2 no column", sw.replace('y2 = "c"', 'y2 = "nope"'))
scase("y2_err no column", sw.replace('y2_err = "c_se"', 'y2_err = "nope"'))
scase("y2min>y2max", sw.replace("y2min = 0.0", "y2min = 2.0"))
scase("out empty", sub(sw,"out",'""'))
scase("fig file empty", sw.replace('file = "FIGDIR/fig6_contrast_map.png"','file = ""'))
scase("fig width huge", sw.replace('kind = "heatmap"','kind = "heatmap"\nwidth = 100000'))
for key in ["lx","height","amp","omega","init_speed","n","periods"]:
    for v in ["nan","inf","1e300","1e12","-1","0"]:
        t = sub(sw,key,v)
        if t: scase(f"{key}={v}", t)
# stderr full: a run with a note or a summary on stderr
case("orbit stderr full", ["orbit","--amp","0.3","--omega","8"], expect="stderr_full")
case("map stderr full", ["map","SPEC","--out","OUT"], files={"SPEC": ms_small}, expect="stderr_full")
case("orbit --out link-to-file keeps link", ["orbit","--amp","0.3","--omega","8","--out","LFILE"])
# merge
case("merge no shards", ["merge","--out","OUT.csv"])
case("merge garbage", ["merge","SHARD","--out","OUT.csv"], files={"SHARD":"a,b\n1,2"})

MUST_REFUSE = {"bifurcation top_range 3", "bifurcation top_range rev", "sweep zmin>zmax", "sweep ymin>ymax", "map sine v0_wall",
    "orbit sine v0-wall", "classify sine v0-wall", "sweep out empty", "map out empty", "validate thresholds empty", "sweep dup values",
    "sweep values empty", "map panels 1000", "map x n 20000 y n 20000", "orbit --out dir", "orbit --out empty"}
for c in cases:
    if c["name"] in MUST_REFUSE and c["expect"] is None: c["expect"] = "refuse"

def bounded(cmd, shell=False, cwd=None):
    """Run in its own process group; on timeout the whole group is ended (it is ours alone)."""
    p = subprocess.Popen(cmd, shell=shell, executable="/bin/bash" if shell else None, cwd=cwd,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, process_group=0)
    try:
        out, err = p.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        raise
    return subprocess.CompletedProcess(cmd, p.returncode, out, err)

def run(c):
    d = os.path.join(W, re.sub(r"[^A-Za-z0-9]+","_",c["name"])[:80])
    shutil.rmtree(d, ignore_errors=True); os.makedirs(d)
    for k,v in c["files"].items():
        v = v.replace("OUT", os.path.join(d,"out")).replace("FIGDIR", os.path.join(d,"fig"))
        open(os.path.join(d,k),"w").write(v)
    args=[]
    for a in c["args"]:
        if a in c["files"]: a = os.path.join(d,a)
        elif a=="OUT": a=os.path.join(d,"out")
        elif a=="OUT.csv": a=os.path.join(d,"out.csv")
        elif a=="DIR": a=os.path.join(d,"adir"); os.makedirs(a, exist_ok=True)
        elif a=="LFULL": a=os.path.join(d,"full"); os.symlink("/dev/full", a)
        elif a=="LFILE": open(os.path.join(d,"real.csv"),"w").write("x"); a=os.path.join(d,"lfile"); os.symlink(os.path.join(d,"real.csv"), a)
        elif a=="LNULL": a=os.path.join(d,"null"); os.symlink("/dev/null", a)
        elif a=="FIFO": a=os.path.join(d,"fifo"); os.mkfifo(a)
        elif a.startswith("nodir/"): a=os.path.join(d,a)
        args.append(a)
    problems=[]
    try:
        if c["pipe_head"]:
            p = bounded(f"{B} {' '.join(args)} | head -3 > /dev/null; echo ${{PIPESTATUS[0]}} >&2", shell=True, cwd=d)
            lines = p.stderr.decode(errors="replace").strip().splitlines()
            rc = int(lines[-1]); err="\n".join(lines[:-1])
            if rc != 0 or err: problems.append(f"pipe: rc={rc} stderr={err[:200]!r}")
            return problems
        if c["expect"]=="stderr_full":
            p = bounded(f"{B} {' '.join(args)} 2>/dev/full", shell=True, cwd=d)
            if p.returncode not in (0,2): problems.append(f"rc={p.returncode} with a full stderr")
        elif c["expect"]=="stdout_full":
            p = bounded(f"{B} {' '.join(args)} > /dev/full", shell=True, cwd=d)
        elif "FIFO" in c["args"]:
            r = subprocess.Popen(["timeout","15","cat", args[args.index("--out")+1]], stdout=subprocess.PIPE)
            p = bounded([B]+args, cwd=d)
            out = r.communicate(timeout=TIMEOUT)[0]
            if not stat.S_ISFIFO(os.stat(args[args.index("--out")+1]).st_mode): problems.append("fifo replaced")
            if not out.startswith(b"n,t"): problems.append("fifo got no csv")
        else:
            p = bounded([B]+args, cwd=d)
    except subprocess.TimeoutExpired:
        return [f"timeout {TIMEOUT}s"]
    err = p.stderr.decode(errors="replace")
    errlines = [l for l in err.splitlines() if l.startswith("error")]
    if "panicked" in err: problems.append("panic: " + err[err.find("panicked"):][:160])
    if p.returncode not in (0,2): problems.append(f"rc={p.returncode}")
    if p.returncode == 2:
        if len(errlines) != 1: problems.append(f"error lines {len(errlines)}: {err[:200]!r}")
        if "Error(" in err or "Custom {" in err or "kind:" in err: problems.append("debug error text: "+err[:200])
    if c["expect"] in ("fail","stdout_full") and p.returncode == 0: problems.append("write to full device reported success")
    if c["expect"] == "refuse" and p.returncode == 0: problems.append("silently accepted")
    if "LFILE" in c["args"] and not os.path.islink(os.path.join(d,"lfile")): problems.append("symlink replaced by a file")
    for l in ("full","null"):
        q=os.path.join(d,l)
        if os.path.lexists(q) and not os.path.islink(q): problems.append(f"link to /dev/{l} replaced by a file")
    if "DIR" in c["args"] and not os.path.isdir(os.path.join(d,"adir")): problems.append("dir replaced")
    # scan outputs
    for root, dirs, files in os.walk(d):
        for f in files:
            fp = os.path.join(root,f)
            if f in c["files"] or os.path.islink(fp): continue
            if f.endswith(".partial") or ".partial" in f:
                if p.returncode != 0 or True: problems.append(f"stray {os.path.relpath(fp,d)}")
            if p.returncode != 0 and not f.endswith(".partial") and f not in c["files"] and not ".partial" in f:
                if not stat.S_ISFIFO(os.stat(fp).st_mode): problems.append(f"failed run left {os.path.relpath(fp,d)}")
            if f.endswith((".csv",".json",".xyz",".txt")) and stat.S_ISREG(os.stat(fp).st_mode):
                t = open(fp,errors="replace").read(5_000_000)
                if re.search(r"(?<![A-Za-z_])(nan|NaN|inf|-inf|Infinity)(?![A-Za-z_])", t): problems.append(f"non-finite in {f}")
    if p.returncode == 0 and c["args"][0]=="orbit" and "--out" not in c["args"]:
        t = p.stdout.decode(errors="replace")
        if re.search(r"(?<![A-Za-z_])(nan|NaN|inf)(?![A-Za-z_])", t): problems.append("non-finite on stdout")
    if p.returncode == 0 and c["args"][0]=="classify":
        t = p.stdout.decode(errors="replace")
        if re.search(r"(?<![A-Za-z_])(nan|NaN|inf)(?![A-Za-z_])", t): problems.append("non-finite on stdout")
    return problems

bad = 0; n = 0
for c in cases:
    if only and only not in c["name"]: continue
    n += 1
    pr = run(c)
    if pr:
        bad += 1
        print(f"UNCLEAN {c['name']}: {'; '.join(pr)}", flush=True)
print(f"{bad} unclean of {n}")
shutil.rmtree(W, ignore_errors=True)
