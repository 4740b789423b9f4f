"""A gymnasium environment of the point-mass dynamics ``x_{t+1} = x_t + dt * a_t``."""

import numpy as np

from ..utils._optional import import_optional

__all__ = ["make_point_mass_env"]


def make_point_mass_env(starts, *, dt, n_steps, max_speed, start_noise=0.0):
    """A gymnasium environment whose state is a position and action a velocity.

    Episodes start at one of ``starts`` (chosen at random, plus Gaussian
    noise of ``start_noise``), last ``n_steps`` steps and have no reward of
    their own (GAIL supplies it from its discriminator).

    Parameters
    ----------
    starts : ndarray of shape (n_starts, n_dims)
        Start positions.
    dt : float
        Time step.
    n_steps : int
        Steps per episode.
    max_speed : float
        Bound on each action coordinate (the action space is a box).
    start_noise : float, default=0.0
        Standard deviation of the noise added to a start.

    Returns
    -------
    env : gymnasium.Env
    """
    gym = import_optional("gymnasium", extra="neural", caller="GAILRegressor")
    starts = np.asarray(starts, dtype=np.float32)
    n_dims = starts.shape[1]

    class PointMassEnv(gym.Env):
        """Position state, velocity action, explicit Euler step."""

        def __init__(self):
            bound = np.full(n_dims, np.inf, dtype=np.float32)
            self.observation_space = gym.spaces.Box(-bound, bound, dtype=np.float32)
            limit = np.full(n_dims, max_speed, dtype=np.float32)
            self.action_space = gym.spaces.Box(-limit, limit, dtype=np.float32)
            self._state = starts[0].copy()
            self._t = 0

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            start = starts[self.np_random.integers(len(starts))]
            noise = self.np_random.normal(scale=start_noise, size=n_dims) if start_noise else 0
            self._state = (start + noise).astype(np.float32)
            self._t = 0
            return self._state.copy(), {}

        def step(self, action):
            action = np.clip(np.asarray(action, dtype=np.float32), -max_speed, max_speed)
            self._state = (self._state + dt * action).astype(np.float32)
            self._t += 1
            return self._state.copy(), 0.0, False, self._t >= n_steps, {}

    return PointMassEnv()
