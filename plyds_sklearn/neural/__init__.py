"""Neural baselines of the PLYDS paper, behind the ``neural`` extra.

- :class:`SDSEFRegressor`: stable dynamical systems through Euclideanizing
  flows (Rana et al., 2020), stable by construction.
- :class:`GAILRegressor`: generative adversarial imitation learning (Ho &
  Ermon, 2016) through the ``imitation`` package; no stability guarantee.

Fitting needs ``pip install 'plyds-sklearn[neural]'`` (PyTorch, imitation,
stable-baselines3, gymnasium); importing this module, ``predict`` and
``rollout`` of a fitted model need NumPy only.
"""

from ._gail import GAILRegressor
from ._sdsef import SDSEFRegressor

__all__ = ["GAILRegressor", "SDSEFRegressor"]
