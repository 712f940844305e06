"""Frozen-latent probes and collapse diagnostics (scikit-learn and scipy, no hand-written fits).

Every linear probe standardises its features first by default (protocol §8: density-matrix features are tiny
deviations from I/8, and an L2-regularised fit on raw features underfits them). The
regularisation strengths are module constants so that each data file can record them.
"""
from __future__ import annotations

import numpy as np

# scikit-learn and scipy.stats are imported where a probe is fitted, not here: `uwm.protocols`
# reads this module's probe kinds, so every process that only draws or checks data would pay
# about 1.5 s for them.

RIDGE_ALPHA = 1.0
"""Ridge penalty of every regression probe (on standardised features)."""
LOGISTIC_C = 1.0
"""Inverse L2 penalty of every classification readout (on standardised features)."""
RIDGE_CV_ALPHAS = tuple(10.0 ** np.arange(-6, 4))
"""The α grid of the raw probe (`probe = raw_cv`): efficient leave-one-out CV over 1e-6…1e3."""


PROBES = ("standardised", "raw_cv")
"""The regression probes (`uwm.protocols.AXES["probe"]`)."""
READOUTS = ("standardised", "raw")
"""The classification readouts (`uwm.protocols.AXES["readout"]`)."""


def _check(kind: str, known: tuple, what: str) -> None:
    if kind not in known:
        raise ValueError(f"unknown {what} {kind!r}; choose one of {', '.join(known)}")


def settings(universe) -> dict:
    """The probes of `universe` (a `uwm.protocols.Universe`: its probe and readout axes), as
    recorded in each data file's config."""
    u = universe
    reg = (f"StandardScaler + Ridge(alpha={RIDGE_ALPHA})" if u.probe == "standardised"
           else f"RidgeCV(alphas=1e-6…1e3) on raw features")
    cls = ("StandardScaler + " if u.readout == "standardised" else "raw features + ") + \
        f"LogisticRegression(C={LOGISTIC_C})"
    return {"regression": reg, "classification": cls}


def ridge_probe(X_train, y_train, *, probe: str):
    """A fitted linear regression probe: standardise → ridge (α = 1), or (`probe` raw_cv) ridge
    on the raw features with α chosen by leave-one-out cross-validation. `probe` is the
    universe's (`Universe.probe`), always passed: a probe never guesses its universe."""
    _check(probe, PROBES, "probe")
    if probe == "raw_cv":
        from sklearn.linear_model import RidgeCV

        return RidgeCV(alphas=RIDGE_CV_ALPHAS).fit(X_train, y_train)
    from sklearn.linear_model import Ridge
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    return make_pipeline(StandardScaler(), Ridge(alpha=RIDGE_ALPHA)).fit(X_train, y_train)


def r2(probe, X, y) -> float:
    """Held-out R², averaged uniformly over outputs when y has several columns."""
    from sklearn.metrics import r2_score

    return float(r2_score(y, probe.predict(X)))


def linear_probe_r2(X_train, y_train, X_test, y_test, *, probe: str) -> float:
    """Held-out R² of `ridge_probe` fitted on the training split."""
    return r2(ridge_probe(X_train, y_train, probe=probe), X_test, y_test)


def logistic_readout(X_train, y_train, *, readout: str):
    """A fitted linear classifier: standardise → logistic regression, or (`readout` raw)
    logistic regression on the raw features (`Universe.readout`, always passed)."""
    _check(readout, READOUTS, "readout")
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    clf = LogisticRegression(C=LOGISTIC_C, max_iter=2000)
    if readout == "raw":
        return make_pipeline(clf).fit(X_train, y_train)
    return make_pipeline(StandardScaler(), clf).fit(X_train, y_train)


def readout_report(clf, X, y) -> dict:
    """Accuracy, predicted-class counts and the mean |logit margin| of a binary readout."""
    pred = clf.predict(X)
    margin = clf.decision_function(X)
    return {"accuracy": float((pred == y).mean()),
            "predicted_counts": [int((pred == c).sum()) for c in (0, 1)],
            "mean_abs_margin": float(np.abs(margin).mean())}


def top1_retrieval(pred, candidates) -> float:
    """Share of rows i whose nearest candidate (Euclidean) is candidates[i]."""
    pred, candidates = np.asarray(pred, float), np.asarray(candidates, float)
    d = ((pred[:, None, :] - candidates[None, :, :]) ** 2).sum(-1)
    return float((d.argmin(1) == np.arange(len(pred))).mean())


def effective_rank(Z) -> float:
    """exp(entropy) of the normalised covariance spectrum (Roy & Vetterli 2007)."""
    Z = np.asarray(Z, float)
    lam = np.clip(np.linalg.eigvalsh(np.cov(Z.T)), 0, None)
    if lam.sum() <= 0:
        return 0.0
    p = lam / lam.sum()
    p = p[p > 0]
    return float(np.exp(-(p * np.log(p)).sum()))


def mean_pairwise_distance(Z) -> float:
    Z = np.asarray(Z, float)
    d = np.sqrt(((Z[:, None, :] - Z[None, :, :]) ** 2).sum(-1))
    n = len(Z)
    return float(d.sum() / (n * (n - 1)))


def welch(a, b) -> dict:
    """Welch's unequal-variance t-test (scipy)."""
    from scipy import stats

    res = stats.ttest_ind(np.asarray(a, float), np.asarray(b, float), equal_var=False)
    return {"t": float(res.statistic), "p": float(res.pvalue)}
