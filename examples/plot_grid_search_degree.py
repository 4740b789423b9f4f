"""
Choosing the degree and the smoothing by cross-validation
=========================================================

The demonstrations of a motion are not independent samples: held-out
scoring must keep each demonstration whole, or the score rewards memorising
neighbouring points. ``GroupKFold`` with the demonstration index as
``groups`` does that; ``GridSearchCV`` then picks ``alpha`` (the field's
half-degree) and the weight of the curvature prior. ``PolynomialDSRegressorCV``
does the same search in one estimator, sharing what the folds have in common.
"""

import matplotlib.pyplot as plt
import pandas as pd
from sklearn.model_selection import GridSearchCV, GroupKFold

from plyds_sklearn import PolynomialDSRegressor, PolynomialDSRegressorCV
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse_scorer

motion = load_lasa("Angle")
X, y, groups = motion.data[::2], motion.target[::2], motion.groups[::2]
search = GridSearchCV(
    PolynomialDSRegressor(beta=1),  # beta=1: a quadratic V, fast fits for the demo
    {"alpha": [2, 3, 4], "smoothing": [0.0, 1e-6, 1e-4]},
    cv=GroupKFold(n_splits=7),  # leave one demonstration out
    scoring=paper_mse_scorer,
)
search.fit(X, y, groups=groups)
print("best:", search.best_params_, f"held-out MSE {-search.best_score_:.1f} (mm/s)^2")

results = pd.DataFrame(search.cv_results_)
table = results.pivot(index="param_alpha", columns="param_smoothing",
                      values="mean_test_score")
print(-table.round(1))

# %%
# Held-out error against the degree: without the prior, high degrees overfit.
fig, ax = plt.subplots(figsize=(6, 4))
for smoothing, group in results.groupby("param_smoothing"):
    ax.errorbar(2 * group["param_alpha"].astype(int), -group["mean_test_score"],
                yerr=group["std_test_score"], marker="o", capsize=3,
                label=f"smoothing = {smoothing:g}")
ax.set(xlabel="degree of f (2 alpha)", ylabel="held-out velocity MSE (mm/s)^2",
       yscale="log", title="Angle, leave-one-demonstration-out")
ax.legend()
fig.tight_layout()
plt.show()
print("best model certified:", search.best_estimator_.certificate_.verified)

# %%
# The same kind of search in one estimator: it refits on all the data and is
# then a certified ``PolynomialDSRegressor``.
model = PolynomialDSRegressorCV(alphas=[3, 4], smoothings=[1e-6, 1e-4], betas=[1], cv=7)
model.fit(X, y, groups=groups)
print(f"PolynomialDSRegressorCV: alpha={model.alpha_}, smoothing={model.smoothing_:g}, "
      f"held-out MSE {-model.best_score_:.1f}, certified {model.certificate_.verified}")
