"""GAILRegressor: generative adversarial imitation of the demonstrations' velocities."""

from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils import check_random_state

from .._base import DynamicalSystemMixin
from .._core._scales import rms_speed
from .._core._demonstrations import demonstration_labels
from .._core._folds import pooled_sample_interval
from ..utils._optional import import_optional
from ..utils._sklearn import Interval, StrOptions, _fit_context
from ._point_mass import make_point_mass_env

__all__ = ["GAILRegressor", "tanh_mlp"]


def tanh_mlp(layers, Z):
    """A tanh MLP's output (linear last layer) for weights ``[(W, b), ...]``."""
    h = Z
    for k, (weight, bias) in enumerate(layers):
        h = h @ weight + bias
        if k < len(layers) - 1:
            h = np.tanh(h)
    return h


def _actor_layers(policy):
    """The deterministic action of a stable-baselines3 ``ActorCriticPolicy`` as
    NumPy weights: its policy MLP, then the action head."""
    torch = import_optional("torch", extra="neural", caller="GAILRegressor")
    layers = []
    modules = [m for m in policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
    for module in [*modules, policy.action_net]:
        layers.append((module.weight.detach().double().numpy().T.copy(),
                       module.bias.detach().double().numpy().copy()))
    return layers


def _train_rounds(trainer, n_timesteps, *, verbose):
    """GAIL's rounds, as ``imitation``'s ``AdversarialTrainer.train`` runs them
    (the generator for ``gen_train_timesteps`` steps, then the discriminator
    ``n_disc_updates_per_round`` times), with its progress bar only when
    ``verbose``."""
    from imitation.util import networks

    n_rounds = n_timesteps // trainer.gen_train_timesteps
    if n_rounds < 1:
        raise ValueError(
            f"n_timesteps={n_timesteps} is less than one GAIL round "
            f"({trainer.gen_train_timesteps} environment steps)."
        )
    rounds = range(n_rounds)
    if verbose:
        from tqdm import tqdm

        rounds = tqdm(rounds, desc="round")
    for _ in rounds:
        trainer.train_gen(trainer.gen_train_timesteps)
        for _ in range(trainer.n_disc_updates_per_round):
            with networks.training(trainer.reward_train):
                trainer.train_disc()
        trainer.logger.dump()


class GAILRegressor(DynamicalSystemMixin, RegressorMixin, BaseEstimator):
    """Generative adversarial imitation learning (GAIL) of a velocity policy.

    The PLYDS paper's adversarial baseline (Ho & Ermon, 2016), through the
    ``imitation`` package, as the paper used it, with stable-baselines3's PPO
    as the generator. The environment is the point mass itself: the state is
    the position (normalised), the action the velocity, ``x <- x + dt a``;
    episodes start at the demonstrations' starts (with a little noise) and
    last as long as a demonstration. The discriminator tells the
    demonstrations' (position, velocity) pairs from the policy's and its
    output is PPO's reward. ``predict`` is the policy's mean action.

    **It has no stability guarantee**, like :class:`~plyds_sklearn.BCRegressor`:
    nothing makes the attractor a fixed point. It has no ``certificate_``.

    Training needs PyTorch, ``imitation``, stable-baselines3 and gymnasium
    (``pip install 'plyds-sklearn[neural]'``); ``predict``, ``rollout`` and a
    pickled model need NumPy only (the policy's weights are copied out).

    Parameters
    ----------
    n_timesteps : int, default=200_000
        Environment steps of PPO in all (GAIL rounds times PPO's rollout).
    n_steps : int, default=100
        Steps per episode of the environment: its time step ``env_dt_`` is
        the median demonstration's duration divided by it. (Not PPO's own
        ``n_steps``, its rollout buffer per environment, which is
        ``max(n_steps, 64)``.)
    n_envs : int, default=4
        Parallel environments (in one process).
    policy_hidden : tuple of int, default=(64, 64)
        The policy and value networks' hidden layers (tanh; PPO's default).
    discriminator_hidden : tuple of int, default=(256, 256)
        The discriminator's hidden layers (ReLU; the paper's two of 256).
    discriminator_learning_rate : float, default=1e-4
        The paper's 1e-4 (Adam).
    n_disc_updates_per_round : int, default=2
        The paper's "1 or 2".
    demo_batch_size : int, default=128
        Demonstration samples per discriminator batch (the paper's 64 or 128).
    gamma : float, default=0.99
        PPO's discount (the paper's).
    start_noise : float, default=0.02
        Noise on the episodes' starts, as a fraction of the data's scale.
    attractor : "auto", array-like of shape (n_dims,) or None, default="auto"
        The target, in the units of ``X``: ``"auto"`` is the mean of the
        demonstrations' final positions, an array is used as given, ``None``
        is the origin (as :class:`~plyds_sklearn.PolynomialDSRegressor`).
    random_state : int, RandomState instance or None, default=None
    verbose : int, default=0
        ``0`` prints nothing during ``fit``; ``1`` or more shows a progress bar
        over GAIL's rounds on standard error (through ``tqdm``, as the
        ``imitation`` package's own training loop does).

    Attributes
    ----------
    policy_layers_ : list of (ndarray, ndarray)
        The policy's weights and biases (normalised units, action in units of
        ``velocity_scale_``).
    velocity_scale_ : float
        RMS demonstrated speed, normalised units.
    action_bound_ : float
        Bound on each action coordinate (three times the fastest
        demonstrated coordinate, in ``velocity_scale_`` units).
    env_dt_ : float
        The environment's time step (time units of the data), the median
        demonstration's duration divided by ``n_steps``.
    attractor_, scale_, max_demo_speed_, n_features_in_, feature_names_in_
        As in :class:`~plyds_sklearn.PolynomialDSRegressor`.

    See Also
    --------
    BCRegressor : Behavioural cloning, the supervised counterpart.

    Notes
    -----
    Demonstrations are found in ``X`` by the jump from one's last sample to
    the next one's first (:func:`~plyds_sklearn.metrics.split_demonstrations`);
    their time step is estimated from positions and velocities.

    References
    ----------
    J. Ho and S. Ermon, "Generative Adversarial Imitation Learning", NeurIPS 2016.
    """

    _parameter_constraints = {
        "n_timesteps": [Interval(Integral, 1, None, closed="left")],
        "n_steps": [Interval(Integral, 2, None, closed="left")],
        "n_envs": [Interval(Integral, 1, None, closed="left")],
        "policy_hidden": [tuple, list],
        "discriminator_hidden": [tuple, list],
        "discriminator_learning_rate": [Interval(Real, 0, None, closed="neither")],
        "n_disc_updates_per_round": [Interval(Integral, 1, None, closed="left")],
        "demo_batch_size": [Interval(Integral, 1, None, closed="left")],
        "gamma": [Interval(Real, 0, 1, closed="right")],
        "start_noise": [Interval(Real, 0, None, closed="left")],
        "attractor": ["array-like", StrOptions({"auto"}), None],
        "random_state": ["random_state"],
        "verbose": ["verbose"],
    }

    def __init__(self, n_timesteps=200_000, *, n_steps=100, n_envs=4,
                 policy_hidden=(64, 64), discriminator_hidden=(256, 256),
                 discriminator_learning_rate=1e-4, n_disc_updates_per_round=2,
                 demo_batch_size=128, gamma=0.99, start_noise=0.02, attractor="auto",
                 random_state=None, verbose=0):
        self.n_timesteps = n_timesteps
        self.n_steps = n_steps
        self.n_envs = n_envs
        self.policy_hidden = policy_hidden
        self.discriminator_hidden = discriminator_hidden
        self.discriminator_learning_rate = discriminator_learning_rate
        self.n_disc_updates_per_round = n_disc_updates_per_round
        self.demo_batch_size = demo_batch_size
        self.gamma = gamma
        self.start_noise = start_noise
        self.attractor = attractor
        self.random_state = random_state
        self.verbose = verbose

    def __setstate__(self, state):
        # a model pickled before verbose existed
        state.setdefault("verbose", 0)
        super().__setstate__(state)

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, sample_weight=None):
        """Train the policy against the discriminator.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
            Demonstrated positions, demonstrations in time order.
        y : array-like of shape (n_samples, n_dims)
            Demonstrated velocities.
        sample_weight : None
            Not supported (GAIL samples demonstrations uniformly); must be None.

        Returns
        -------
        self : GAILRegressor
        """
        if sample_weight is not None:
            raise ValueError("GAILRegressor does not support sample_weight; pass None.")
        torch = import_optional("torch", extra="neural", caller="GAILRegressor")
        import_optional("imitation", extra="neural", caller="GAILRegressor")
        from imitation.algorithms.adversarial.gail import GAIL
        from imitation.data.types import Transitions
        from imitation.rewards.reward_nets import BasicRewardNet
        from imitation.util import logger
        from imitation.util.networks import RunningNorm
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import DummyVecEnv

        Z, Zdot, weights, demos = self._validate_demonstrations(X, y)
        labels = demonstration_labels(demos, len(Z))
        starts = np.array([Z[demo[0]] for demo in demos])
        demo_duration = (pooled_sample_interval(Z, Zdot, labels)
                         * np.median([len(d) for d in demos]))
        self.velocity_scale_ = rms_speed(Zdot, weights)
        actions = Zdot / self.velocity_scale_
        self.action_bound_ = 3.0 * float(np.max(np.abs(actions)))
        self.env_dt_ = float(demo_duration / self.n_steps)
        seed = int(check_random_state(self.random_state).randint(2**31))
        torch.manual_seed(seed)

        def make_env():
            return make_point_mass_env(
                starts, dt=self.env_dt_ * self.velocity_scale_, n_steps=self.n_steps,
                max_speed=self.action_bound_, start_noise=self.start_noise,
            )

        venv = DummyVecEnv([make_env] * self.n_envs)
        venv.seed(seed)
        ppo_n_steps = max(self.n_steps, 64)  # PPO's rollout buffer per environment
        learner = PPO(
            "MlpPolicy", venv, n_steps=ppo_n_steps, batch_size=64, gamma=self.gamma,
            seed=seed, verbose=0, device="cpu",
            policy_kwargs={"net_arch": list(self.policy_hidden)},
        )
        reward_net = BasicRewardNet(
            venv.observation_space, venv.action_space,
            hid_sizes=tuple(self.discriminator_hidden), normalize_input_layer=RunningNorm,
        )
        demos = Transitions(
            obs=Z[:-1].astype(np.float32), acts=actions[:-1].astype(np.float32),
            infos=np.array([{}] * (len(Z) - 1)), next_obs=Z[1:].astype(np.float32),
            dones=np.zeros(len(Z) - 1, dtype=bool),
        )
        trainer = GAIL(
            demonstrations=demos, demo_batch_size=min(self.demo_batch_size, len(Z) - 1),
            gen_replay_buffer_capacity=ppo_n_steps * self.n_envs,
            n_disc_updates_per_round=self.n_disc_updates_per_round, venv=venv,
            gen_algo=learner, reward_net=reward_net,
            disc_opt_kwargs={"lr": self.discriminator_learning_rate},
            init_tensorboard=False, custom_logger=logger.configure(format_strs=[]),
        )
        _train_rounds(trainer, self.n_timesteps, verbose=self.verbose)
        self.policy_layers_ = _actor_layers(learner.policy)
        return self

    def _normalised_velocity(self, Z):
        action = np.clip(tanh_mlp(self.policy_layers_, Z), -self.action_bound_,
                         self.action_bound_)
        return self.velocity_scale_ * action
