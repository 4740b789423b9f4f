"""The numeric core: pure functions (and plain data classes) under the estimators.

Polynomial bases (``_polynomial``), conic programs (``_conic``), the
sum-of-squares decrease condition and its verification (``_sos``), the
Lyapunov steps (``_lyapunov``), the certified fit (``_certified_fit``), the
factor of its loss (``_loss_factor``), its f-step with the coefficients
eliminated (``_reduced_field``), its priors (``_smoothness``, ``_tube``),
cross-validation folds (``_folds``), integration (``_rollout``) and
independent pieces of one fit in threads (``_threads``). Nothing here knows
about estimators; the estimators of the package root and of its subpackages
call these functions.
"""
