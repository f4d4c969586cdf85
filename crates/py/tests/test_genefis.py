import csv
import pickle
import subprocess

import numpy as np
import pytest

import hexafly


def mackey_glass(n, tau=17, dt=0.1, seed=0):
    """Mackey–Glass by Euler substeps, sampled at unit time."""
    hist = int(tau / dt)
    x = [1.2] * (hist + 1)
    out = []
    for i in range(n * 10):
        xt, xl = x[-1], x[-1 - hist]
        x.append(xt + dt * (0.2 * xl / (1 + xl**10) - 0.1 * xt))
        if i % 10 == 9:
            out.append(x[-1])
    return np.array(out)


def test_defaults_are_the_rust_defaults():
    import json

    assert hexafly.Genefis().get_params() == json.loads(hexafly._hexafly.genefis_defaults())


def test_predictions_equal_hexafly_learn(tmp_path, hexafly_bin):
    s = mackey_glass(1400)
    X = np.stack([s[0:-24], s[6:-18], s[12:-12], s[18:-6]], axis=1)
    y = s[24:]
    train, test = slice(0, 800), slice(900, 1300)
    for name, sl in (("train", train), ("test", test)):
        with open(tmp_path / f"{name}.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["a", "b", "c", "d", "y"])
            for row, t in zip(X[sl], y[sl]):
                w.writerow([repr(float(v)) for v in row] + [repr(float(t))])
    out = tmp_path / "out"
    subprocess.run(
        [hexafly_bin, "learn", "--train", tmp_path / "train.csv", "--test", tmp_path / "test.csv", "--out", out],
        check=True, capture_output=True,
    )
    with open(out / "predictions.csv") as f:
        frozen = np.array([float(r["frozen"]) for r in csv.DictReader(f)])
    # Through the CSV's text, as the command line reads it.
    def read(name):
        with open(tmp_path / f"{name}.csv") as f:
            rows = list(csv.reader(f))[1:]
        a = np.array(rows, dtype=float)
        return a[:, :-1], a[:, -1]

    Xtr, ytr = read("train")
    Xte, _ = read("test")
    g = hexafly.Genefis().fit(Xtr, ytr)
    np.testing.assert_array_equal(g.predict(Xte), frozen)
    assert g.n_rules_ >= 2


def test_the_refit_option_equals_hexafly_learn_and_restarts_on_a_change(tmp_path, hexafly_bin):
    # A function that changes halfway: the refit's detector restarts its
    # window, and Python and the command line give the same predictions.
    rng = np.random.default_rng(5)
    X = rng.uniform(-1, 1, (4000, 2))
    y = np.where(np.arange(4000) < 2000, np.sin(3 * X[:, 0]) * X[:, 1], np.cos(2 * X[:, 1]) - X[:, 0] ** 2)
    y = y + 0.02 * rng.standard_normal(4000)
    with open(tmp_path / "d.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["a", "b", "y"])
        for row, t in zip(X, y):
            w.writerow([repr(float(v)) for v in row] + [repr(float(t))])
    out = tmp_path / "out"
    r = subprocess.run(
        [hexafly_bin, "learn", "--train", tmp_path / "d.csv", "--out", out, "--refit-every", "200", "--refit-window", "1500"],
        check=True, capture_output=True, text=True,
    )
    assert "refit          every 200 over the last 1500 samples" in r.stdout
    with open(out / "predictions.csv") as f:
        cli = np.array([float(row["prequential"]) for row in csv.DictReader(f)])
    g = hexafly.Genefis(refit_every=200, refit_window=1500).fit(X, y)
    np.testing.assert_allclose(g.prequential_, cli, rtol=1e-12, atol=1e-12)
    assert g.counts_["refits"] >= 5
    assert g.counts_["refit_changes"] >= 1
    # Off by default: the same as no refit at all.
    assert hexafly.Genefis().fit(X, y).counts_["refits"] == 0


def test_bad_refit_settings_are_value_errors_that_name_the_key():
    X, y = np.zeros((5, 2)), np.zeros(5)
    for key, bad in (("refit_every", -1), ("refit_every", 2.5), ("refit_window", 0), ("refit_window", "big")):
        with pytest.raises(ValueError, match=rf"{key} should be a whole number in \[[01], 10000000\]"):
            hexafly.Genefis(**{key: bad}).fit(X, y)


def test_a_batch_equals_one_sample_at_a_time():
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, (300, 2))
    y = np.sin(3 * X[:, 0]) * X[:, 1]
    a = hexafly.Genefis().fit(X, y)
    b = hexafly.Genefis()
    for row, t in zip(X, y):
        b.partial_fit(row, t)
    np.testing.assert_array_equal(a.predict(X), b.predict(X))
    assert (a.n_rules_, a.counts_) == (b.n_rules_, b.counts_)


def test_it_learns_a_nonlinear_function_better_than_a_line():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (3000, 2))
    y = np.sin(np.pi * X[:, 0]) + 0.5 * X[:, 1] ** 2
    Xt = rng.uniform(-1, 1, (500, 2))
    yt = np.sin(np.pi * Xt[:, 0]) + 0.5 * Xt[:, 1] ** 2
    g = hexafly.Genefis().fit(X, y)
    A = np.c_[np.ones(len(X)), X]
    w = np.linalg.lstsq(A, y, rcond=None)[0]
    lin = np.sqrt(np.mean((np.c_[np.ones(len(Xt)), Xt] @ w - yt) ** 2))
    ours = np.sqrt(np.mean((g.predict(Xt) - yt) ** 2))
    assert ours < 0.5 * lin, (ours, lin)


def test_pickling_keeps_the_model():
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, (400, 3))
    y = X @ [1.0, -2.0, 0.5] + np.cos(2 * X[:, 0])
    g = hexafly.Genefis(r_max=8).fit(X, y)
    h = pickle.loads(pickle.dumps(g))
    np.testing.assert_array_equal(g.predict(X), h.predict(X))
    assert h.get_params() == g.get_params() and h.n_rules_ == g.n_rules_
    # Both go on learning identically.
    g.partial_fit(X[:50], y[:50])
    h.partial_fit(X[:50], y[:50])
    np.testing.assert_array_equal(g.predict(X), h.predict(X))


def test_bad_parameters_and_data_are_value_errors_with_the_cli_messages():
    X, y = np.zeros((5, 2)), np.zeros(5)
    with pytest.raises(ValueError, match=r"g should be in \(0, 1\], but is 1.5"):
        hexafly.Genefis(g=1.5, growth="paper-literal").fit(X, y)
    with pytest.raises(ValueError, match=r"r_max should be in \[1, 4096\]"):
        hexafly.Genefis(r_max=0).fit(X, y)
    # A value of the wrong kind says what kind, not serde's "expected usize".
    for bad in (-3, 2.5, "3", None):
        with pytest.raises(ValueError, match=r"r_max should be a whole number \(its default is 32\), but is"):
            hexafly.Genefis(r_max=bad).fit(X, y)
    with pytest.raises(ValueError, match=r"coverage should be a number \(its default is [0-9.]+\), but is \"wide\""):
        hexafly.Genefis(coverage="wide").fit(X, y)
    with pytest.raises(ValueError, match="growth"):
        hexafly.Genefis(growth="sometimes").fit(X, y)
    with pytest.raises(ValueError, match="contains NaN"):
        hexafly.Genefis().fit(np.array([[0.0, np.nan]]), [1.0])
    g = hexafly.Genefis().fit(X + np.arange(5)[:, None], y)
    with pytest.raises(ValueError, match="expecting 2 features"):
        g.predict(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="inconsistent numbers of samples"):
        hexafly.Genefis().fit(X, np.zeros(4))


# scikit-learn's own conventions check. Skipped checks and why:
SKIPPED = {}


def test_scikit_learn_check_estimator():
    sklearn = pytest.importorskip("sklearn")
    from sklearn.utils.estimator_checks import check_estimator

    failures = check_estimator(hexafly.Genefis(), on_fail=None, expected_failed_checks=SKIPPED)
    bad = [f for f in failures if f["status"] == "failed"]
    assert not bad, "\n".join(f"{f['check_name']}: {f['exception']}" for f in bad)


def test_damaged_pickles_are_value_errors_never_panics():
    """Issue 25: single-bit flips of a fitted model's pickle (every 5th bit,
    so every byte is hit) either load a model that works or raise an
    ordinary exception; none reaches Rust's index checks as a
    PanicException, which `except Exception` would not catch."""
    rng = np.random.default_rng(3)
    X = rng.normal(size=(200, 3))
    y = X @ [1.0, 2.0, 3.0] + np.sin(X[:, 0])
    good = pickle.dumps(hexafly.Genefis().fit(X, y))
    refused = 0
    for i in range(0, len(good) * 8, 5):
        bad = bytearray(good)
        bad[i // 8] ^= 1 << (i % 8)
        try:
            m = pickle.loads(bytes(bad))
            m.predict(X[:4])
            m.partial_fit(X[:10], y[:10])
            m.predict(X[:4])
        except Exception:  # noqa: BLE001 - any ordinary exception is a refusal
            refused += 1
        except BaseException as e:  # pragma: no cover - the defect this test exists for
            pytest.fail(f"bit {i}: {type(e).__name__}: {e}")
    assert refused > 0, "some flips must be refused"
    # A snapshot whose input count does not fit its model is refused by name.
    blob = bytearray(pickle.loads(good)._core.snapshot())
    assert blob[0] == 3, "postcard's first varint is k"
    blob[0] = 1
    with pytest.raises(ValueError, match="not a GENEFIS snapshot: its input count does not fit its model"):
        hexafly._hexafly.GenefisCore.restore(bytes(blob))


def test_targets_that_overflow_least_squares_are_value_errors():
    """Issue 25: `fit(X, y * 1e308)` was accepted and predicted NaN."""
    X = np.linspace(0.0, 1.0, 40).reshape(-1, 2)
    with pytest.raises(ValueError, match=r"y should be in \[-1e150, 1e150\]"):
        hexafly.Genefis().fit(X, X[:, 0] * 1e308)
    m = hexafly.Genefis().fit(X, X[:, 0] * 1e100)
    assert np.all(np.isfinite(m.predict(X)))


def test_a_thin_fit_says_so_and_a_good_one_says_nothing():
    rng = np.random.default_rng(0)
    # 150 samples in ten dimensions: the rule base grows past what the data can support.
    X = rng.normal(size=(150, 10))
    y = X @ rng.normal(size=10) + rng.normal(size=150)
    m = hexafly.Genefis().fit(X, y)
    assert any("per parameter" in w for w in m.warnings_), (m.n_rules_, m.warnings_)
    # A smooth two-input function with plenty of data: nothing to say.
    X = rng.uniform(-1, 1, (3000, 2))
    m = hexafly.Genefis().fit(X, np.sin(3 * X[:, 0]) * X[:, 1])
    assert m.warnings_ == [], m.warnings_


def test_a_rule_base_no_better_than_a_linear_fit_says_so():
    rng = np.random.default_rng(1)
    # Ten inputs, the target a plane plus a bend along the diagonal: the
    # target bends along every input (all fully relevant), every sample is
    # novel to the rules, and they do worse than a plane through the data
    # (on six data seeds, each time). A bend along one input of ten the
    # relevance finds, and there the rules win.
    X = rng.uniform(-1, 1, (5000, 10))
    y = 0.3 * X @ rng.normal(size=10) + np.sin(3 * X.sum(1) / np.sqrt(10)) + rng.normal(0, 0.1, 5000)
    m = hexafly.Genefis().fit(X, y)
    assert np.all(m.input_relevance_ == 1.0), m.input_relevance_
    assert any("online linear least-squares fit" in w for w in m.warnings_), m.warnings_
    y = 0.3 * X @ rng.normal(size=10) + np.sin(3 * X[:, 0]) + rng.normal(0, 0.1, 5000)
    m = hexafly.Genefis().fit(X, y)
    assert not any("online linear least-squares fit" in w for w in m.warnings_), m.warnings_
    # Two inputs, the same kind of bend: the rules beat the plane by far.
    X = X[:, :2]
    m = hexafly.Genefis().fit(X, np.sin(np.pi * X[:, 0]) * X[:, 1] + rng.normal(0, 0.1, 5000))
    assert not any("linear" in w for w in m.warnings_), m.warnings_


def test_the_linear_stack_follows_the_better_of_the_rules_and_a_plane():
    rng = np.random.default_rng(4)
    # Ten inputs, a plane plus noise: the rule base alone loses to least
    # squares frozen; stacked, the output follows the plane.
    X = rng.uniform(-1, 1, (6000, 10))
    y = X @ np.linspace(-2, 2, 10) + rng.normal(0, 0.2, 6000)
    ls = np.linalg.lstsq(np.column_stack([np.ones(5000), X[:5000]]), y[:5000], rcond=None)[0]
    mse = lambda p: float(np.mean((p - y[5000:]) ** 2))
    m_ls = mse(np.column_stack([np.ones(1000), X[5000:]]) @ ls)
    stacked = hexafly.Genefis().fit(X[:5000], y[:5000])
    alone = hexafly.Genefis(linear_stack=False).fit(X[:5000], y[:5000])
    assert stacked.stack_weight_ < 0.3 and alone.stack_weight_ == 1.0
    assert mse(stacked.predict(X[5000:])) < 1.05 * m_ls < mse(alone.predict(X[5000:]))
    # Two inputs and a bend: the weight stays with the rules.
    m = hexafly.Genefis().fit(X[:, :2], np.sin(np.pi * X[:, 0]) * X[:, 1])
    assert m.stack_weight_ > 0.9
    for bad in ("yes", 1, None):
        with pytest.raises(ValueError, match="linear_stack should be true or false"):
            hexafly.Genefis(linear_stack=bad).fit(X[:5], y[:5])
        with pytest.raises(ValueError, match="fresh_layout should be true or false"):
            hexafly.Genefis(fresh_layout=bad).fit(X[:5], y[:5])


def test_a_fresh_layout_follows_the_relevance_verdict():
    rng = np.random.default_rng(6)
    # Six inputs, the target bends along two: at the relevance's first
    # verdict a fresh rule base starts, laid out with the new weights, and
    # replaces the old one; without it (the ablation) none does.
    X = rng.uniform(-1, 1, (5000, 6))
    y = np.sin(3 * X[:, 0]) * X[:, 1] + 0.5 * X[:, 2] + rng.normal(0, 0.1, 5000)
    m = hexafly.Genefis().fit(X, y)
    off = hexafly.Genefis(fresh_layout=False).fit(X, y)
    assert m.counts_["linear_changes"] == 0
    assert m.counts_["rule_bases_replaced"] == 1 and off.counts_["rule_bases_replaced"] == 0
    assert np.all(m.input_relevance_[2:] < 0.1)


def test_the_relevance_names_the_inputs_the_target_bends_along():
    rng = np.random.default_rng(5)
    # Eight inputs; the target bends along the first two, the third enters
    # linearly, the rest not at all.
    X = rng.uniform(-1, 1, (6000, 8))
    y = np.sin(3 * X[:, 0]) * X[:, 1] + 0.5 * X[:, 2] + rng.normal(0, 0.1, 6000)
    m = hexafly.Genefis().fit(X[:5000], y[:5000])
    assert m.input_relevance_.shape == (8,)
    assert np.all(m.input_relevance_[:2] == 1.0), m.input_relevance_
    assert np.all(m.input_relevance_[2:] == 0.02), m.input_relevance_
    # Too few samples to tell: every input relevant.
    assert np.all(hexafly.Genefis().fit(X[:500], y[:500]).input_relevance_ == 1.0)


def test_threads_sharing_one_model_take_turns():
    """Issue 25: threads on one Genefis raised "Already borrowed". They now
    take turns: the model learns every batch once, as in one thread."""
    import threading

    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (4000, 3))
    y = np.sin(X).sum(1)
    batches = np.array_split(np.arange(4000), 8)
    shared, errors = hexafly.Genefis(), []

    def learn(idx):
        try:
            shared.partial_fit(X[idx], y[idx])
            shared.predict(X[:50])
        except Exception as e:  # noqa: BLE001
            errors.append(repr(e))

    threads = [threading.Thread(target=learn, args=(b,)) for b in batches]
    [t.start() for t in threads]
    [t.join() for t in threads]
    assert errors == []
    # Every batch was learned, each once.
    assert shared.n_samples_seen_ == 4000
    assert pickle.loads(pickle.dumps(shared)).predict(X[:5]).shape == (5,)
    with pytest.raises(ValueError, match=r"Genefis parameters: sigma0 is nan, but settings take finite numbers"):
        hexafly.Genefis(sigma0=float("nan")).fit(X[:10], y[:10])
