"""
Choosing the polynomial degree with GridSearchCV and GroupKFold
===============================================================

The demonstrations of a motion are not independent samples: held-out
scoring must keep each demonstration whole, or the score rewards memorising
neighbouring points. ``GroupKFold`` with the demonstration index as
``groups`` does that; ``GridSearchCV`` then picks ``alpha`` (the field's
half-degree) and the ridge weight ``lambda2``.
"""

import matplotlib.pyplot as plt
import pandas as pd
from sklearn.model_selection import GridSearchCV, GroupKFold

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse_scorer

motion = load_lasa("Angle")
search = GridSearchCV(
    PolynomialDSRegressor(),
    {"alpha": [1, 2, 3], "lambda2": [0.0, 1e-3]},
    cv=GroupKFold(n_splits=7),  # leave one demonstration out
    scoring=paper_mse_scorer,
)
search.fit(motion.data, motion.target, groups=motion.groups)
print("best:", search.best_params_, f"held-out MSE {-search.best_score_:.1f} (mm/s)^2")

results = pd.DataFrame(search.cv_results_)
table = results.pivot(index="param_alpha", columns="param_lambda2",
                      values="mean_test_score")
print(-table.round(1))

# %%
# Held-out error against the degree: without ridge, degree 6 overfits.
fig, ax = plt.subplots(figsize=(6, 4))
for lambda2, group in results.groupby("param_lambda2"):
    ax.errorbar(2 * group["param_alpha"].astype(int), -group["mean_test_score"],
                yerr=group["std_test_score"], marker="o", capsize=3,
                label=f"lambda2 = {lambda2:g}")
ax.set(xlabel="degree of f (2 alpha)", ylabel="held-out velocity MSE (mm/s)^2",
       yscale="log", title="Angle, leave-one-demonstration-out")
ax.legend()
fig.tight_layout()
plt.show()
print("best model certified:", search.best_estimator_.certificate_.verified)
