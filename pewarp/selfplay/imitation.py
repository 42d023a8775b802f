"""Behaviour cloning of a scripted pursuer into the pursuers' PPO actor and critic, before the warm-up.

``selfplay.imitation_iterations`` rollouts are played with the pursuers flown by the scripted teacher
(``selfplay.imitation_teacher``, a ``ref:NAME`` of ``pewarp.opponents``) against the warm-up's anchors. Each
rollout goes through the learner's own RSL-RL storage: ``PPO.act`` records the observations and the critic's
values, the teacher's action replaces the sampled one, and ``compute_returns`` gives the TD(lambda) returns
of the teacher's games (bootstrapped with the critic, as PPO does). Then, for ``ppo.num_learning_epochs``
epochs over ``ppo.num_mini_batches`` mini-batches, one Adam step (an optimizer of its own, ``selfplay.imitation_learning_rate``)
on the mean squared error of the actor's mean against the teacher's action plus ``ppo.value_loss_coef``
times the critic's squared error against the returns; last, both observation normalizers take in the
rollout, as after a PPO update. The policy's std is left as it is: PPO then explores around the teacher.

Why: a skill that exploration does not find, such as the swerve round an obstacle that a pursuer flying at
10 m/s has to start 10-20 m out, is shown instead of searched for. The critic learns the teacher's returns at
the same time, so that the first PPO updates after the cloning are made with advantages of a critic that
already knows what the policy is worth, not one that starts from zero.
"""

from __future__ import annotations

import datetime
import time

import torch
from rsl_rl.extensions import Symmetry

from pewarp.rl.vecenv import TeamVecEnv

def fmt_time(seconds: float) -> str:
    """A duration as H:MM:SS (the progress lines' ETA)."""
    return str(datetime.timedelta(seconds=int(max(seconds, 0))))


CYCLE = 5
"""The imitation's rollouts visit the curriculum's progress 0, 1/4, 1/2, 3/4 and 1 in turn."""


def clone_teacher(alg, optimizer: torch.optim.Optimizer, env: TeamVecEnv, teacher, num_steps: int, epochs: int,
                  mini_batches: int, value_coef: float, reward_scale: float, max_grad_norm: float) -> dict:
    """One rollout of ``teacher`` (``obs -> actions``) in ``env`` (its opponent set), then the regression by
    ``optimizer`` (over the actor's and the critic's parameters; see ``imitation_optimizer``).

    Returns the mean losses of the regression: ``imitation`` (actor, squared action error per row) and
    ``value`` (critic), and ``mean_reward`` (per decision and row, in the game's units)."""
    reward_sum = torch.zeros((), device=env.device)
    obs = env.get_observations()
    labelled = LABEL in alg.storage.observations.keys()  # the teacher loss's storage keeps the labels too
    alg.eval_mode()
    with torch.inference_mode():
        for _ in range(num_steps):
            a = teacher(obs).to(env.device)
            if labelled:
                obs[LABEL] = a.float()
            alg.act(obs)  # observations and values into the transition (its sampled action is not played)
            alg.transition.actions = a
            obs, rew, dones, extras = env.step(a)
            reward_sum += rew.mean()
            alg.process_env_step(obs, rew * reward_scale, dones, extras)
        alg.compute_returns(obs)
    alg.train_mode()
    st = alg.storage
    sums = {"imitation": 0.0, "value": 0.0}
    n = 0
    for batch in st.mini_batch_generator(mini_batches, epochs):
        mean = alg.actor(batch.observations)  # the deterministic output: the policy's mean
        values = alg.critic(batch.observations)
        bc = (mean - batch.actions).pow(2).sum(-1).mean()
        vl = (values - batch.returns).pow(2).mean()
        _step(optimizer, bc + value_coef * vl, max_grad_norm)
        sums["imitation"] += float(bc.detach())
        sums["value"] += float(vl.detach())
        n += 1
    flat = st.observations.flatten(0, 1)
    alg.actor.update_normalization(flat)
    alg.critic.update_normalization(flat)
    st.clear()
    out = {k: v / max(n, 1) for k, v in sums.items()}
    out["mean_reward"] = float(reward_sum) / num_steps
    return out


def _step(optimizer: torch.optim.Optimizer, loss: torch.Tensor, max_grad_norm: float) -> None:
    """One clipped gradient step of ``optimizer`` on ``loss`` (PPO's ``max_grad_norm`` over all its parameters)."""
    optimizer.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_([p for group in optimizer.param_groups for p in group["params"]], max_grad_norm)
    optimizer.step()


class TeacherLoss(Symmetry):
    """The teacher's term in PPO's loss (``selfplay.teacher_loss_coef``): ``coef`` times the squared error between
    the actor's mean action and the teacher's action, at the observations of each mini-batch, that is at the
    states the learner itself reached (DAgger's labels, Ross et al. 2011, inside the one loss and the one Adam
    of PPO, as the supervised KL term of AlphaStar's league).

    RSL-RL's PPO has one place for an extra actor loss: its symmetry extension, whose ``compute_loss(actor,
    batch, n)`` is added, times ``mirror_loss_coeff``, to the surrogate and value losses before the one
    gradient step (and whose mean is reported as the update's ``symmetry`` loss). This class fills that place
    and augments no data. The runner sets ``coef`` before each pursuer update (``teacher_coef``).

    Why inside the loss: regressing onto the teacher in separate steps with an optimizer of its own
    (``imitation_dagger_iterations``) after each PPO update made two optimizers pull at the same weights, and
    the cloned pursuers lost more than without it."""

    def __init__(self, teacher, coef: float):
        self.env = None
        self.teacher = teacher
        self.use_data_augmentation = False
        self.use_mirror_loss = True
        self.mirror_loss_coeff = float(coef)

    def augment_batch(self, batch, original_batch_size: int) -> None:
        """No data augmentation."""

    def compute_loss(self, actor, batch, original_batch_size: int) -> torch.Tensor:
        """The term on this mini-batch. PPO's update has just run the actor on it: its distribution's mean is
        taken from there (one forward and one backward pass for the whole loss, not a second forward here)."""
        n = original_batch_size
        obs = batch.observations[:n]
        if LABEL in obs.keys():  # stored by the rollout (with_label)
            target = obs[LABEL]
        else:
            with torch.no_grad():
                target = self.teacher(obs)
        return (actor.output_mean[:n] - target).pow(2).sum(-1).mean()


def teacher_coef(cfg: dict, iteration: int) -> float:
    """``selfplay.teacher_loss_coef`` at the pursuers' PPO iteration ``iteration`` (counted from 0 over the
    warm-up and every phase): held, or faded linearly to zero over ``selfplay.teacher_loss_iterations``."""
    sp = cfg["selfplay"]
    c, n = float(sp["teacher_loss_coef"]), int(sp["teacher_loss_iterations"])
    return c if n == 0 else c * max(0.0, 1.0 - iteration / n)


LABEL = "teacher"
"""The observation group in which the rollout stores the teacher's action at each state (``with_label``): the
storage keeps it beside the observations, so a mini-batch carries its labels and the teacher runs once per state of
a rollout, not once per epoch."""


def attach_teacher_loss(alg, teacher, cfg: dict) -> TeacherLoss | None:
    """Put the teacher's term into a pursuer learner's PPO loss when ``selfplay.teacher_loss_coef`` is set; returns
    it (None when unset). The learner's storage gains the ``LABEL`` group."""
    if float(cfg["selfplay"]["teacher_loss_coef"]) <= 0:
        return None
    term = TeacherLoss(teacher, teacher_coef(cfg, 0))
    alg.symmetry = term
    st = alg.storage
    st.observations[LABEL] = torch.zeros(st.num_transitions_per_env, st.num_envs, 3, device=st.device)
    return term


def with_label(obs, teacher):
    """``obs`` (a TensorDict of one side) with the teacher's action at those states in its ``LABEL`` group."""
    with torch.inference_mode():
        obs[LABEL] = teacher(obs).to(obs["policy"].device).float()
    return obs


def update_with_teacher(alg, term: TeacherLoss, coef: float) -> dict:
    """A pursuer learner's PPO update with ``term`` weighted by ``coef``; its losses report the term as ``teacher``
    (RSL-RL names the extension's loss ``symmetry``) and its weight as ``teacher_coef``."""
    term.mirror_loss_coeff = coef
    losses = alg.update()
    losses["teacher"] = losses.pop("symmetry")
    losses["teacher_coef"] = term.mirror_loss_coeff
    return losses


def teacher_of(runner):
    """The scripted teacher (``selfplay.imitation_teacher``), made once per runner."""
    if runner.teacher is None:
        from pewarp.opponents import imitation_teacher

        runner.teacher = imitation_teacher(runner.cfg)
    return runner.teacher


def imitation_optimizer(runner) -> torch.optim.Optimizer:
    """The imitation's own Adam over the pursuers' actor and critic (kept on the runner for the DAgger steps).

    Not the learner's: PPO's optimizer must start fresh. Adam's second moments, left small by the regression's
    converged gradients, made PPO's first update (gradients about ten times larger, through the 1 / std^2 of a
    std of 0.1) take steps far beyond the learning rate: the cloned mean action moved by more than 1 (the
    action's norm limit) in one update, and 86% captures fell to 29%."""
    if runner.imitation_opt is None:
        alg = runner.algs["pursuer"]
        runner.imitation_opt = torch.optim.Adam(list(alg.actor.parameters()) + list(alg.critic.parameters()),
                                                 lr=runner.cfg["selfplay"]["imitation_learning_rate"])
    return runner.imitation_opt


def dagger_step(runner) -> float:
    """After a PPO update of the pursuers: one epoch of the actor's regression onto the teacher's actions at the
    states of the rollout just learned from (DAgger, Ross et al. 2011: the teacher labels the states the learner
    itself reaches, so that its own mistakes are corrected, not only the teacher's path). Returns the mean
    squared action error."""
    cfg = runner.cfg
    alg = runner.algs["pursuer"]
    optimizer = imitation_optimizer(runner)
    obs = alg.storage.observations.flatten(0, 1)  # (the storage keeps its tensors after the update)
    with torch.no_grad():
        labels = teacher_of(runner)(obs)
    rows = labels.shape[0]
    k = int(cfg["ppo"]["num_mini_batches"])
    order = torch.randperm(rows, device=labels.device)
    total, n = 0.0, 0
    for idx in order.chunk(k):
        loss = (alg.actor(obs[idx]) - labels[idx]).pow(2).sum(-1).mean()
        _step(optimizer, loss, cfg["ppo"]["max_grad_norm"])
        total += float(loss.detach())
        n += 1
    return total / max(n, 1)


def imitate(runner, print_fn=print) -> list[dict]:
    """The imitation stage of a ``SelfPlayRunner`` (see the module doc): the pursuers' learner is trained on
    ``selfplay.imitation_iterations`` rollouts of the teacher against the warm-up's anchors, over the
    curriculum's values in turn (``CYCLE``). Returns one row of losses per rollout (also written to TensorBoard as Imitation/*)."""
    cfg = runner.cfg
    sp, ppo = cfg["selfplay"], cfg["ppo"]
    iters = int(sp["imitation_iterations"])
    side = "pursuer"
    env, alg = runner.envs[side], runner.algs[side]
    teacher = teacher_of(runner)
    anchors = runner.anchor_groups(side, 1.0, -1)  # the warm-up's scripted evaders (phase -1: its own draw)
    env.opponent = runner.opponent_fn("evader", anchors)
    optimizer = imitation_optimizer(runner)
    w = runner.writer(side)
    rows = []
    t0 = time.perf_counter()
    for k in range(iters):
        # the curriculum's values in turn, 0, 1/4, ..., 1, again and again: every cone and sphere size the warm-up
        # will play, so that the observation normalizers learn their spread (a value held fixed here would be
        # normalized by a std of zero: the warm-up's first cone, 0.1 in units of pos_scale away, came in at 10
        # std and undid the cloned policy at once), and the full spheres, where the teacher has to avoid
        # (games run on across rollouts, as in training: a game's spheres have the size of the moment it started)
        runner.game.curriculum.set_progress((k % CYCLE) / (CYCLE - 1))
        row = clone_teacher(alg, optimizer, env, teacher, cfg["train"]["num_steps_per_env"], ppo["num_learning_epochs"],
                            ppo["num_mini_batches"], ppo["value_loss_coef"], runner.reward_scale, ppo["max_grad_norm"])
        rows.append(row)
        if w is not None:
            for key, v in row.items():
                w.add_scalar(f"Imitation/{key}", v, k)
        per = (time.perf_counter() - t0) / (k + 1)
        print_fn(f"[imitation of ref:{sp['imitation_teacher']}] it {k + 1:>3}/{iters} | action error "
                 f"{row['imitation']:.4f} | value error {row['value']:.4f} | reward/decision {row['mean_reward']:7.3f} "
                 f"| ETA {fmt_time(per * (iters - k - 1))}", flush=True)
    runner.game.curriculum.set_progress(0.0)
    runner.game.reset()  # the warm-up starts from fresh games
    return rows
