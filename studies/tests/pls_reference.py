"""Reference numbers for studies/tests/pls_sklearn.rs.

Fits scikit-learn's PLSRegression (scale=True, NIPALS, default tol and max_iter) on a fixed
3x3 design of screw speed x screw:agitator ratio with made-up but realistic mass flows, and an
ordinary least squares fit of the same quadratic terms (numpy lstsq, scipy Student-t and F),
and prints the results as Rust constants.

Run:  python3 studies/tests/pls_reference.py
(checked with scikit-learn 1.9.1, numpy 2.4.6, scipy 1.17.1)
"""

import numpy as np
import scipy.stats
import sklearn
from sklearn.cross_decomposition import PLSRegression
from sklearn.model_selection import LeaveOneOut, cross_val_predict

# speed [rpm], ratio [-], mean flow [kg/h], sd of flow [kg/h]; speed outer, ratio inner.
DATA = [
    (96.0, 3.0, 11.82, 0.61),
    (96.0, 15.0, 11.45, 0.74),
    (96.0, 35.0, 10.93, 1.12),
    (170.0, 3.0, 20.71, 0.83),
    (170.0, 15.0, 20.12, 1.05),
    (170.0, 35.0, 19.04, 1.68),
    (243.0, 3.0, 29.38, 1.02),
    (243.0, 15.0, 28.61, 1.41),
    (243.0, 35.0, 26.95, 2.37),
]
OFF_DESIGN = [(130.0, 8.0), (200.0, 25.0), (243.0, 3.0)]


def terms(s, r):
    return [s, r, s * r, s * s, r * r]


def design(points):
    return np.array([terms(s, r) for s, r in points])


def rust(name, values):
    flat = np.asarray(values, dtype=float).ravel()
    body = ", ".join(repr(float(v)) for v in flat)
    print(f"const {name}: [f64; {flat.size}] = [{body}];")


X = design([(d[0], d[1]) for d in DATA])
Y = np.array([[d[2], d[3]] for d in DATA])
X_off = design(OFF_DESIGN)

print(f"// scikit-learn {sklearn.__version__}, numpy {np.__version__}, scipy {scipy.__version__}")
for k in (2, 3, 5):
    for label, y in (("PLS2", Y), ("PLS1_MEAN", Y[:, :1]), ("PLS1_SD", Y[:, 1:])):
        pls = PLSRegression(n_components=k, scale=True).fit(X, y)
        coef = pls.coef_  # (n_targets, n_features), original units of X and y
        intercept = pls.intercept_ - coef @ X.mean(axis=0)  # for uncentred X
        tag = f"{label}_K{k}"
        rust(f"{tag}_COEF", coef)  # row-major, one row a response
        rust(f"{tag}_INTERCEPT", intercept)
        rust(f"{tag}_PRED_OFF", pls.predict(X_off))  # row-major, one row a point
        pred_loo = cross_val_predict(PLSRegression(n_components=k, scale=True), X, y, cv=LeaveOneOut())
        press = (((y - pred_loo) / y.std(axis=0, ddof=1)) ** 2).sum()
        ss = (((y - y.mean(axis=0)) / y.std(axis=0, ddof=1)) ** 2).sum()
        rust(f"{tag}_Q2", [1.0 - press / ss])

# Ordinary least squares on [1, terms]: 9 points, 6 parameters, 3 residual degrees of freedom.
A = np.column_stack([np.ones(len(X)), X])
n, p = A.shape
dof = n - p
for j, name in enumerate(("MEAN", "SD")):
    y = Y[:, j]
    beta, *_ = np.linalg.lstsq(A, y, rcond=None)
    resid = y - A @ beta
    rss = resid @ resid
    sigma2 = rss / dof
    cov = sigma2 * np.linalg.inv(A.T @ A)
    t = beta / np.sqrt(np.diag(cov))
    p_t = 2.0 * scipy.stats.t.sf(np.abs(t), dof)
    rust(f"OLS_{name}_BETA", beta)
    rust(f"OLS_{name}_P_TERM", p_t)
    # Partial F-test of a factor: drop every term that contains it.
    factor_p = []
    for keep in ([0, 2, 5], [0, 1, 4]):  # without speed: 1, r, r^2; without ratio: 1, s, s^2
        Ar = A[:, keep]
        br, *_ = np.linalg.lstsq(Ar, y, rcond=None)
        rr = y - Ar @ br
        rss_r = rr @ rr
        q = p - len(keep)
        f = ((rss_r - rss) / q) / (rss / dof)
        factor_p.append(scipy.stats.f.sf(f, q, dof))
    rust(f"OLS_{name}_P_FACTOR", factor_p)
