#!/usr/bin/env python3
"""GENEFIS beside the online learners people use (river) and two batch
references (scikit-learn), on streams the defaults were chosen on and on
streams they were not.

Every method sees the same arrays. Two protocols per stream:

- prequential (river's ``evaluate.progressive_val_score``: predict each
  training sample, then learn it), scored as NDEI over the training part;
- frozen: after one pass over the training part, the model predicts the
  test part without learning, scored as NDEI over the test part.

NDEI = RMSE / standard deviation of the scored targets (1 = predicting
the mean). Speed: training samples per second of the prequential pass
(GENEFIS learns a whole array in one call, as a user of its
``partial_fit`` does). The batch methods (scikit-learn) have no
prequential score.

Streams:

- tuning: ``hexafly learn-suite``'s five entries (the data its defaults
  were chosen on), read from ``hexafly learn-suite --data``;
- held-out (never used to choose a default; scored once per change):
  river's Friedman, FriedmanDrift (lea, gra, gsg), Planes2D and Mv;
  Mackey–Glass 50 steps ahead and with delay 30; a Narendra plant driven
  by random steps and tested on a chirp; a smooth function with
  Student-t noise (ν = 2); river's TrumpApproval and scikit-learn's
  diabetes data (both ship with the packages).

GENEFIS runs twice: with its defaults, and with the opt-in global refit
of its consequents (``REFIT``), which is slower and often more accurate.
On the drift streams GENEFIS is also trained on the data after the last
change alone, and both are scored on the same test part. Six data seeds
of y = sin(x1)·x2 and of three ten-input river streams show how much a
score owes to the seed.

Usage: python bench/learners.py [--quick] [--out DIR]
(HEXAFLY_BIN: the command line, default target/release/hexafly).
Writes DIR/learners.json and DIR/learners.md (default out/learners), with a
manifest DIR/.learners-files of their SHA-256. An existing DIR is used only
when it holds nothing but the files an earlier run listed there, unchanged;
otherwise the script stops before any work (exit status 2) and names what
is there. The files move into place together when both are written.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

import hexafly

ROOT = pathlib.Path(__file__).resolve().parents[3]
QUICK = False
MANIFEST = ".learners-files"


# ---------------------------------------------------------------- output


class OutError(Exception):
    """An output folder this script may not write into."""


def _sha256(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def foreign_entries(out):
    """The entries of an existing folder `out` that no earlier run of this
    script wrote there: everything but the manifest and the files it lists
    with their hash unchanged."""
    listed = {}
    m = out / MANIFEST
    if m.is_file() and not m.is_symlink():
        for line in m.read_text(errors="replace").splitlines():
            digest, _, name = line.partition("  ")
            if name and "/" not in name and len(digest) == 64:
                listed[name] = digest
    foreign = []
    for e in sorted(out.iterdir()):
        if e.name == MANIFEST and e.is_file() and not e.is_symlink():
            continue
        ours = e.name in listed and e.is_file() and not e.is_symlink() and _sha256(e) == listed[e.name]
        if not ours:
            foreign.append(e.name)
    return foreign


def check_out(out):
    """Refuse an `--out` that is not a folder, or that holds anything an
    earlier run did not write."""
    if not out.exists():
        up = out.parent
        while not up.exists():
            up = up.parent
        if not up.is_dir():
            raise OutError(f"--out {out}: {up} is a file, not a folder; nothing was written")
        return
    if not out.is_dir():
        raise OutError(f"--out {out}: is a file, not a folder; nothing was written")
    foreign = foreign_entries(out)
    if foreign:
        more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
        raise OutError(
            f"--out {out}: holds `{foreign[0]}`{more}, which no earlier run of learners.py wrote there "
            "(or which was changed since); choose another folder, nothing was written"
        )


def commit(out, files):
    """Write `files` ({name: text}) and the manifest into `out`, all or
    nothing: they are written into a staging folder beside `out`, which
    then takes its place. An earlier result is moved aside first and
    deleted only after the new one is in place (it holds only files an
    earlier run wrote, checked again here); a failure puts it back."""
    check_out(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = pathlib.Path(tempfile.mkdtemp(prefix=f".{out.name}.learners-tmp-", dir=out.parent))
    try:
        # mkdtemp makes the folder private (0700); the result gets the mode
        # a plain mkdir would give it.
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(stage, 0o777 & ~mask)
        lines = []
        for name, text in files.items():
            (stage / name).write_text(text)
            lines.append(f"{_sha256(stage / name)}  {name}\n")
        (stage / MANIFEST).write_text("".join(lines))
        if not out.exists():
            os.rename(stage, out)
            return
        aside = pathlib.Path(tempfile.mkdtemp(prefix=f".{out.name}.learners-old-", dir=out.parent))
        os.rmdir(aside)
        os.rename(out, aside)
        try:
            os.rename(stage, out)
        except BaseException:
            os.rename(aside, out)
            raise
        shutil.rmtree(aside)
    finally:
        if stage.exists():
            shutil.rmtree(stage)


def parse_args(argv):
    ap = argparse.ArgumentParser(description="GENEFIS beside river's and scikit-learn's regressors.")
    ap.add_argument("--quick", action="store_true", help="shorter streams (2,000 training samples)")
    ap.add_argument("--out", type=pathlib.Path, default=ROOT / "out" / "learners", help="output folder (default out/learners)")
    a = ap.parse_args(argv)
    # A symlinked --out stays a symlink: the folder it points at is replaced.
    a.out = pathlib.Path(os.path.realpath(a.out))
    return a


def ndei(y, p):
    y, p = np.asarray(y, float), np.asarray(p, float)
    s = y.std()
    return float(np.sqrt(np.mean((y - p) ** 2)) / s) if s > 0 else float("nan")


# ---------------------------------------------------------------- streams


def suite_streams():
    """The five entries of `hexafly learn-suite`, as it writes them."""
    exe = os.environ.get("HEXAFLY_BIN", str(ROOT / "target" / "release" / "hexafly"))
    d = pathlib.Path(tempfile.mkdtemp()) / "suite"
    try:
        subprocess.run([exe, "learn-suite", "--data", str(d)], check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError) as e:
        shutil.rmtree(d.parent, ignore_errors=True)
        why = e.stderr.decode(errors="replace").strip() if isinstance(e, subprocess.CalledProcessError) else str(e)
        print(f"learners.py: HEXAFLY_BIN={exe}: `learn-suite --data` failed: {why}", file=sys.stderr)
        print("  (build it with `cargo build --release`, or set HEXAFLY_BIN); nothing was written", file=sys.stderr)
        sys.exit(2)
    out = []
    for name in ["mackey-glass-85", "mackey-glass-6", "plant", "friedman-4", "shift"]:
        tr = np.loadtxt(d / f"{name}-train.csv", delimiter=",", skiprows=1)
        te = np.loadtxt(d / f"{name}-test.csv", delimiter=",", skiprows=1)
        out.append(dict(name=name, part="tuning", X=tr[:, :-1], y=tr[:, -1], Xt=te[:, :-1], yt=te[:, -1]))
    shutil.rmtree(d.parent, ignore_errors=True)
    return out


def river_arrays(ds, n, encode=None):
    X, y = [], []
    for x, t in ds.take(n):
        row = encode(x) if encode else [float(x[k]) for k in sorted(x)]
        X.append(row)
        y.append(float(t))
    return np.array(X), np.array(y)


def mv_encode(x):
    # Mv's nominal features one-hot encoded, the numbers as they are.
    row = []
    for k in sorted(x):
        v = x[k]
        if k == 3:
            row += [float(v == c) for c in ("red", "green", "brown")]
        elif k == 7:
            row.append(float(v == "yes"))
        elif k == 8:
            row.append(float(v == "large"))
        else:
            row.append(float(v))
    return row


def mackey_glass(n, tau=17, dt=0.1, seed=0):
    """x' = 0.2 x(t−τ)/(1 + x(t−τ)^10) − 0.1 x, RK4 with the delayed value
    held over a step, sampled every 1 time unit."""
    rng = np.random.default_rng(seed)
    hist = int(tau / dt)
    x = list(1.2 + 0.01 * rng.standard_normal(hist + 1))
    per = int(1 / dt)
    out = []
    f = lambda xt, xd: 0.2 * xd / (1 + xd**10) - 0.1 * xt
    for k in range((n + 200) * per):
        xd = x[-hist - 1]
        xt = x[-1]
        k1 = f(xt, xd)
        k2 = f(xt + dt / 2 * k1, xd)
        k3 = f(xt + dt / 2 * k2, xd)
        k4 = f(xt + dt * k3, xd)
        x.append(xt + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
        if k % per == 0:
            out.append(x[-1])
    return np.array(out[200:])


def mg_stream(name, horizon, tau, n_train, n_test, seed):
    s = mackey_glass(n_train + n_test + horizon + 40, tau=tau, seed=seed)
    lags = [18, 12, 6, 0]
    rows = range(18, len(s) - horizon)
    X = np.array([[s[t - l] for l in lags] for t in rows])
    y = np.array([s[t + horizon] for t in rows])
    return dict(name=name, part="held-out", X=X[:n_train], y=y[:n_train], Xt=X[-n_test:], yt=y[-n_test:])


def narendra(u):
    y = np.zeros(len(u) + 1)
    for k in range(1, len(u)):
        y[k + 1] = y[k] * y[k - 1] * (y[k] + 2.5) / (1 + y[k] ** 2 + y[k - 1] ** 2) + u[k]
    X = np.column_stack([y[1:-1], y[:-2], u[1:]])
    return X, y[2:]


def narx_stream(n_train, n_test, seed):
    rng = np.random.default_rng(seed)
    # Training input: random steps, each held 5–40 samples, in [−2, 2].
    u = []
    while len(u) < n_train + 1:
        u += [rng.uniform(-2, 2)] * int(rng.integers(5, 41))
    X, y = narendra(np.array(u[: n_train + 1]))
    # Test input: a chirp it never saw, 0.01 → 0.1 cycles per sample.
    k = np.arange(n_test + 1)
    ut = 1.5 * np.sin(2 * np.pi * (0.01 * k + 0.5 * (0.09 / n_test) * k**2))
    Xt, yt = narendra(ut)
    return dict(name="narx-steps-chirp", part="held-out", X=X, y=y, Xt=Xt, yt=yt)


def heavy_tail_stream(n_train, n_test, seed):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-3, 3, (n_train + n_test, 2))
    f = np.sin(X[:, 0]) * X[:, 1]
    y = f + 0.1 * rng.standard_t(2, len(f))
    # Scored against the function itself: the noise is what it must ignore.
    return dict(name="sin-t-noise", part="held-out", X=X[:n_train], y=y[:n_train], Xt=X[n_train:], yt=f[n_train:])


def split(name, X, y, n_test, part="held-out", **kw):
    return dict(name=name, part=part, X=X[:-n_test], y=y[:-n_test], Xt=X[-n_test:], yt=y[-n_test:], **kw)


def held_out_streams():
    from river import datasets

    n = 2000 if QUICK else 5000
    nt = 500 if QUICK else 1000
    out = []
    X, y = river_arrays(datasets.synth.Friedman(seed=7), n + nt)
    out.append(split("friedman", X, y, nt))
    # FriedmanDrift: the last change before the test part; "after" = the
    # training samples from there on.
    for kind, pos, after in [
        ("lea", (n // 4, n // 2, 3 * n // 4), 3 * n // 4),
        ("gra", (n // 3, 2 * n // 3), 2 * n // 3),
        ("gsg", (n // 3, 2 * n // 3), 2 * n // 3 + n // 10),
    ]:
        kw = dict(drift_type=kind, position=pos, seed=11)
        if kind == "gsg":
            kw["transition_window"] = n // 10
        X, y = river_arrays(datasets.synth.FriedmanDrift(**kw), n + nt)
        out.append(split(f"friedman-drift-{kind}", X, y, nt, after=after))
    X, y = river_arrays(datasets.synth.Planes2D(seed=3), n + nt)
    out.append(split("planes2d", X, y, nt))
    X, y = river_arrays(datasets.synth.Mv(seed=5), n + nt, encode=mv_encode)
    out.append(split("mv", X, y, nt))
    out.append(mg_stream("mackey-glass-50", 50, 17, n, nt, seed=21))
    out.append(mg_stream("mackey-glass-tau30", 6, 30, n, nt, seed=22))
    out.append(narx_stream(n, nt, seed=23))
    out.append(heavy_tail_stream(n, nt, seed=24))
    X, y = river_arrays(datasets.TrumpApproval(), 1001)
    out.append(split("trump-approval", X, y, 200))
    from sklearn.datasets import load_diabetes

    d = load_diabetes()
    out.append(split("diabetes", d.data, d.target.astype(float), 88))
    return out


# ---------------------------------------------------------------- methods


#: The opt-in global refit as the bench runs it (docs/learner.md).
REFIT = dict(refit_every=250, refit_window=3000)
#: The ablation of the linear stack: the rule base's output alone.
ALONE = dict(linear_stack=False)


def run_genefis(s, **params):
    m = hexafly.Genefis(**params)
    t = time.perf_counter()
    m.fit(s["X"], s["y"])
    dt = time.perf_counter() - t
    return dict(
        preq=ndei(s["y"], m.prequential_), frozen=ndei(s["yt"], m.predict(s["Xt"])), rate=len(s["y"]) / dt,
        rules=int(m.n_rules_),
    )


def run_linear_ls(s):
    """Exact least squares: recursive (prequential) and batch (frozen)."""
    X = np.column_stack([np.ones(len(s["X"])), s["X"]])
    k = X.shape[1]
    w = np.zeros(k)
    P = np.eye(k) * 1e6
    pred = np.empty(len(X))
    t = time.perf_counter()
    for i, (x, y) in enumerate(zip(X, s["y"])):
        pred[i] = x @ w
        Px = P @ x
        g = Px / (1 + x @ Px)
        w = w + g * (y - pred[i])
        P = P - np.outer(g, Px)
    dt = time.perf_counter() - t
    wb, *_ = np.linalg.lstsq(X, s["y"], rcond=None)
    Xt = np.column_stack([np.ones(len(s["Xt"])), s["Xt"]])
    return dict(preq=ndei(s["y"], pred), frozen=ndei(s["yt"], Xt @ wb), rate=len(X) / dt)


def river_models():
    from river import forest, linear_model, neighbors, preprocessing, rules, tree

    sc = preprocessing.StandardScaler
    return {
        "river LinearRegression": lambda: sc() | linear_model.LinearRegression(),
        "river KNN (window 1000)": lambda: sc()
        | neighbors.KNNRegressor(n_neighbors=5, engine=neighbors.LazySearch(window_size=1000)),
        "river HoeffdingAdaptiveTree": lambda: sc() | tree.HoeffdingAdaptiveTreeRegressor(seed=0),
        "river AMRules": lambda: sc() | rules.AMRules(),
        "river ARF": lambda: sc() | forest.ARFRegressor(seed=0),
    }


def run_river(make, s):
    from river import evaluate, metrics, stream

    m = make()
    t = time.perf_counter()
    rmse = evaluate.progressive_val_score(stream.iter_array(s["X"], s["y"]), m, metrics.RMSE())
    dt = time.perf_counter() - t
    pt = [m.predict_one(x) for x, _ in stream.iter_array(s["Xt"], s["yt"])]
    pt = [0.0 if v is None else v for v in pt]
    return dict(preq=float(rmse.get()) / float(np.std(s["y"])), frozen=ndei(s["yt"], pt), rate=len(s["y"]) / dt)


def run_sklearn(kind, s):
    from sklearn.neighbors import KNeighborsRegressor
    from sklearn.neural_network import MLPRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    if kind == "knn":
        m = make_pipeline(StandardScaler(), KNeighborsRegressor(n_neighbors=5))
    else:
        m = make_pipeline(
            StandardScaler(),
            MLPRegressor(hidden_layer_sizes=(32, 32), max_iter=300 if QUICK else 1000, random_state=0),
        )
    t = time.perf_counter()
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m.fit(s["X"], s["y"])
    dt = time.perf_counter() - t
    return dict(preq=None, frozen=ndei(s["yt"], m.predict(s["Xt"])), rate=len(s["y"]) / dt)


def river_seeds():
    """Six data seeds of three ten-input river streams (the held-out
    lengths): GENEFIS's frozen NDEI and warnings beside exact least
    squares', so a single seed's luck shows."""
    from river import datasets

    n = 2000 if QUICK else 5000
    nt = 500 if QUICK else 1000
    makers = {
        "friedman": lambda sd: datasets.synth.Friedman(seed=sd),
        "planes2d": lambda sd: datasets.synth.Planes2D(seed=sd),
        "friedman-drift-gra": lambda sd: datasets.synth.FriedmanDrift(
            drift_type="gra", position=(n // 3, 2 * n // 3), seed=sd
        ),
    }
    out = []
    for name, make in makers.items():
        for seed in range(100, 106):
            X, y = river_arrays(make(seed), n + nt)
            s = split(name, X, y, nt)
            m = hexafly.Genefis()
            m.fit(s["X"], s["y"])
            out.append(
                dict(
                    stream=name,
                    seed=seed,
                    frozen=ndei(s["yt"], m.predict(s["Xt"])),
                    ls=run_linear_ls(s)["frozen"],
                    warned=bool(m.warnings_),
                )
            )
    return out


def main(argv=None):
    global QUICK
    args = parse_args(sys.argv[1:] if argv is None else argv)
    QUICK = args.quick
    try:
        check_out(args.out)
    except OutError as e:
        print(f"learners.py: {e}", file=sys.stderr)
        sys.exit(2)
    streams = suite_streams() + held_out_streams()
    methods = {
        "GENEFIS": run_genefis,
        "GENEFIS + refit": lambda s: run_genefis(s, **REFIT),
        "GENEFIS, rule base alone": lambda s: run_genefis(s, **ALONE),
        "linear LS": run_linear_ls,
    }
    for name, make in river_models().items():
        methods[name] = lambda s, make=make: run_river(make, s)
    methods["sklearn KNN (batch)"] = lambda s: run_sklearn("knn", s)
    methods["sklearn MLP 32×32 (batch)"] = lambda s: run_sklearn("mlp", s)
    results = []
    for s in streams:
        row = dict(stream=s["name"], part=s["part"], n_train=len(s["y"]), n_test=len(s["yt"]), features=s["X"].shape[1])
        for m, f in methods.items():
            t = time.perf_counter()
            row[m] = f(s)
            print(f"{s['name']:22s} {m:28s} {row[m]['frozen']:.4f} ({time.perf_counter() - t:.1f} s)", flush=True)
        if "after" in s:
            post = dict(s, X=s["X"][s["after"] :], y=s["y"][s["after"] :])
            row["GENEFIS, after the change only"] = run_genefis(post)
            row["GENEFIS + refit, after the change only"] = run_genefis(post, **REFIT)
        results.append(row)
    # Seeds of one stream: does growth depend on the first samples?
    spread = []
    for seed in range(6):
        rng = np.random.default_rng(100 + seed)
        X = rng.uniform(-3, 3, (3000, 2))
        y = np.sin(X[:, 0]) * X[:, 1] + rng.normal(0, 0.1, 3000)
        r = run_genefis(dict(X=X[:2500], y=y[:2500], Xt=X[2500:], yt=y[2500:]))
        spread.append(dict(seed=100 + seed, frozen=r["frozen"], rules=r["rules"]))
    report = dict(methods=list(methods), streams=results, seeds=spread, river_seeds=river_seeds(), quick=QUICK)
    files = {"learners.json": json.dumps(report, indent=1) + "\n", "learners.md": markdown(report)}
    try:
        commit(args.out, files)
    except OutError as e:
        print(f"learners.py: {e}", file=sys.stderr)
        sys.exit(2)
    print(markdown(report))
    print(f"wrote {args.out}")


#: Within this fraction of least squares' NDEI, GENEFIS ties it rather
#: than beats or loses (where the linear stack follows the linear fit, the
#: two differ in the last digits).
TIE = 0.01


def vs_ls(g, ls):
    return "yes" if g < (1 - TIE) * ls else ("tie" if g <= (1 + TIE) * ls else "no")


def markdown(rep):
    river = [m for m in rep["methods"] if m.startswith("river")]
    out = []
    for proto in ["frozen", "preq"]:
        title = "Frozen test NDEI" if proto == "frozen" else "Prequential NDEI (training part)"
        ms = [m for m in rep["methods"] if proto == "frozen" or not m.startswith("sklearn")]
        out.append(f"{title}; the best of each row in bold.\n")
        out.append("| stream | part | " + " | ".join(ms) + " |")
        out.append("|---|---|" + "---|" * len(ms))
        for r in rep["streams"]:
            vals = [r[m][proto] for m in ms]
            best = min(v for v in vals if v is not None and not math.isnan(v))
            cells = ["—" if v is None else (f"**{v:.4f}**" if v == best else f"{v:.4f}") for v in vals]
            out.append(f"| {r['stream']} | {r['part']} | " + " | ".join(cells) + " |")
        out.append("")
    out.append("Training samples per second (prequential pass; batch fit for scikit-learn).\n")
    out.append("| stream | " + " | ".join(rep["methods"]) + " |")
    out.append("|---|" + "---|" * len(rep["methods"]))
    for r in rep["streams"]:
        out.append(f"| {r['stream']} | " + " | ".join(f"{r[m]['rate']:.0f}" for m in rep["methods"]) + " |")
    out.append("")
    # The criteria, per stream and protocol.
    out.append("Against the criteria (GENEFIS vs linear LS; vs the best river model; speed vs the fastest river model it matches within 1.5×):\n")
    out.append("| stream | protocol | beats LS | GENEFIS / best river | best river | speed ratio |")
    out.append("|---|---|---|---|---|---|")
    for r in rep["streams"]:
        for proto in ["frozen", "preq"]:
            g = r["GENEFIS"][proto]
            ls = r["linear LS"][proto]
            best_m = min(river, key=lambda m: r[m][proto])
            ratio = g / r[best_m][proto]
            matched = [m for m in river if g <= 1.5 * r[m][proto]]
            fast = r["GENEFIS"]["rate"] / max(r[m]["rate"] for m in matched) if matched else None
            # Below 10×, one decimal: rounded to a whole number, 0.7× read "1×" and 0.4× "0×".
            speed = "— (matches none)" if fast is None else f"{fast:.1f}×" if fast < 10 else f"{fast:.0f}×"

            out.append(
                f"| {r['stream']} | {proto} | {vs_ls(g, ls)} | {ratio:.2f} | {best_m.removeprefix('river ')} | {speed} |"
            )
    out.append("")
    def tally(name):
        """(beats, ties, loses) against least squares, within 1.5× of the best
        river model, and the pairs, over every (stream, protocol) pair."""
        pairs = [(r, p) for r in rep["streams"] for p in ["frozen", "preq"]]
        v = [vs_ls(r[name][p], r["linear LS"][p]) for r, p in pairs]
        within = sum(r[name][p] <= 1.5 * min(r[m][p] for m in river) for r, p in pairs)
        return v.count("yes"), v.count("tie"), v.count("no"), within, len(pairs)

    yes, tie, no, within, n = tally("GENEFIS")
    out.append(
        f"GENEFIS beats linear LS by more than {TIE:.0%} in {yes} of {n} (stream, protocol) pairs, ties it (within {TIE:.0%}) in {tie} and loses in {no}; it is within 1.5× of the best river model in {within} of {n}.\n"
    )
    variants = [
        ("GENEFIS + refit", f"(`refit_every={REFIT['refit_every']}`, `refit_window={REFIT['refit_window']}`)"),
        ("GENEFIS, rule base alone", "(`linear_stack=False`)"),
    ]
    for name, how in variants:
        if not all(name in r for r in rep["streams"]):
            continue
        yes, tie, no, within, n = tally(name)
        out.append(
            f"{name} {how} beats linear LS by more than {TIE:.0%} in {yes} of {n} pairs, ties it in {tie} and loses in {no}; it is within 1.5× of the best river model in {within} of {n}.\n"
        )
    drift = [r for r in rep["streams"] if "GENEFIS, after the change only" in r]
    if drift:
        out.append("Drift streams: frozen test NDEI of GENEFIS trained on the whole stream and on the data after the last change alone.\n")
        refit = all("GENEFIS + refit, after the change only" in r for r in drift)
        out.append("| stream | whole stream | after the change only |" + (" + refit, whole stream | + refit, after the change only |" if refit else ""))
        out.append("|---|---|---|" + ("---|---|" if refit else ""))
        for r in drift:
            line = f"| {r['stream']} | {r['GENEFIS']['frozen']:.4f} | {r['GENEFIS, after the change only']['frozen']:.4f} |"
            if refit:
                line += f" {r['GENEFIS + refit']['frozen']:.4f} | {r['GENEFIS + refit, after the change only']['frozen']:.4f} |"
            out.append(line)
        out.append("")
    s = rep["seeds"]
    f = [x["frozen"] for x in s]
    out.append(
        f"Six data seeds of y = sin(x1)·x2 + N(0, 0.1²) (2,500 training samples): frozen NDEI {min(f):.4f} to {max(f):.4f} (median {float(np.median(f)):.4f}), rules {', '.join(str(x['rules']) for x in s)}.\n"
    )
    rs = rep.get("river_seeds", [])
    if rs:
        out.append(
            "Six data seeds (100–105) of three ten-input river streams: GENEFIS's frozen NDEI against exact least squares', and the seeds on which `warnings_` says something.\n"
        )
        out.append("| stream | GENEFIS frozen NDEI (min / median / max) | linear LS (min / median / max) | seeds GENEFIS beats / ties / loses to LS | seeds with a warning |")
        out.append("|---|---|---|---|---|")
        for name in dict.fromkeys(r["stream"] for r in rs):
            g = [r["frozen"] for r in rs if r["stream"] == name]
            ls = [r["ls"] for r in rs if r["stream"] == name]
            v = [vs_ls(a, b) for a, b in zip(g, ls)]
            warned = sum(r["warned"] for r in rs if r["stream"] == name)
            span = lambda v: f"{min(v):.3f} / {float(np.median(v)):.3f} / {max(v):.3f}"
            out.append(f"| {name} | {span(g)} | {span(ls)} | {v.count('yes')} / {v.count('tie')} / {v.count('no')} | {warned}/{len(g)} |")
        out.append("")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    main()
