"""Self-play over one shared batched game: two learners, one per side, RSL-RL PPO (``train.algo: ppo``, the
default) or skrl SAC (``train.algo: sac``, ``pewarp.rl.sac``), trained by the same loop, schedule and pool.

Alternating mode: each phase trains one side for K iterations against a frozen snapshot of the other
side drawn from the opponent pool (inferred in batch inside the env step); at the end of the phase a
snapshot of the side that learned joins the pool. Simultaneous mode (the paper's Algorithm 1): both
sides act in one rollout and both update every iteration.

A run directory holds ``config.yaml`` (the resolved task), ``checkpoint.pt`` (the latest state of
both sides, pool, curriculum and counters, written atomically), ``phase_NNN.pt`` at each phase end,
and TensorBoard events under ``pursuer/`` and ``evader/`` whose steps continue across phases and
resumes.

Under torchrun (``pewarp.selfplay.distributed``) every rank runs this loop on an engine of its own, with games of
its own, and the learners average their gradients over the ranks (RSL-RL PPO's multi-GPU path); the pool, the
curriculum (its count of games ended summed over the ranks), the snapshots and every counter stay identical on
every rank, and only rank 0 writes checkpoints, TensorBoard events and progress lines.
"""

from __future__ import annotations

import math
import os
import time

import torch
from rsl_rl.utils import check_nan
from torch.utils.tensorboard import SummaryWriter

from pewarp.checkpoint import frozen
from pewarp.config import check_minibatches
from pewarp.engine import Game, resolve_device
from pewarp.game import kernels as K
from pewarp.rl.ppo import build_ppo
from pewarp.rl.sac import algo_of, build_sac
from pewarp.rl.vecenv import SIDES, TeamVecEnv, other_side
from pewarp.selfplay import distributed as D
from pewarp.selfplay import imitation as IM
from pewarp.selfplay import mixing as M
from pewarp.selfplay.pool import OpponentPool, OutcomeTally
from pewarp.selfplay.schedule import schedule
from pewarp.selfplay.state import RunState

def build_learner(env: TeamVecEnv, cfg: dict, device: str, multi_gpu: dict | None = None):
    """The learner of one side: RSL-RL PPO, or with ``train.algo: sac`` skrl's SAC behind the same calls
    (``pewarp.rl.sac.SACLearner``: act, process_env_step, compute_returns, train_mode, update, get_policy,
    learning_rate, save, load). SAC has no multi-GPU path here: ``multi_gpu`` with SAC is a DistributedError."""
    if algo_of(cfg) == "sac":
        if multi_gpu is not None:
            raise D.DistributedError(SAC_NOT_DISTRIBUTED)
        return build_sac(env, cfg, device)
    return build_ppo(env, cfg, device, multi_gpu)


SAC_NOT_DISTRIBUTED = ("--algo sac (train.algo: sac) does not run under torchrun: skrl's SAC learner here has no "
                       "gradient averaging over processes; train it in one process (python train/run.py ...)")


def _silent(*_, **__) -> None:
    pass


class SelfPlayRunner(RunState):
    """Trains both sides of a task by self-play; see the module docstring."""

    def __init__(self, cfg: dict, run_dir: str | None, device: str | None = None, num_games: int | None = None,
                 seed: int | None = None, print_fn=print, check_for_nan: bool = False):
        self.cfg = cfg
        # The engine sanitizes NaN/inf actions and never emits NaN, so RSL-RL's per-step NaN check (a host
        # synchronization every step) is off by default; bad actions are counted in Game/bad_actions.
        self.check_for_nan = check_for_nan
        self.algo = algo_of(cfg)
        self.rank, self.world = D.rank(), D.world_size()  # 0 and 1 without torchrun
        self.is_main = self.rank == 0
        self.reward_scale = float(cfg[self.algo]["reward_scale"])
        self.run_dir = run_dir
        self.device = resolve_device(device)
        self.print = print_fn if self.is_main else _silent  # progress lines from rank 0 only
        tr = cfg["train"]
        self.num_games = int(num_games or tr["num_games"])
        if self.algo == "ppo":
            check_minibatches(cfg, self.num_games)  # before anything is allocated
        self.seed = int(cfg["seed"] if seed is None else seed)
        self._seed_arg = self.seed  # (a resume's seed moves with the iterations done; the per-rank RNG starts there)
        torch.manual_seed(self.seed)
        self.game = Game(cfg, self.num_games, self.device, D.rank_seed(self.seed))  # rank 0 (and alone): self.seed
        self.envs = {s: TeamVecEnv(self.game, s) for s in SIDES}
        self.algs = {s: build_learner(self.envs[s], cfg, self.device, D.multi_gpu_cfg()) for s in SIDES}
        self._episodes = None
        if self.world > 1:
            for s in SIDES:  # built from the same seed already; rank 0's weights and normalizers, to be sure
                self.algs[s].broadcast_parameters()
            self._rank_rng()
            import warp as wp

            self._episodes = wp.to_torch(self.game.curriculum.episodes)  # games ended, summed over the ranks
            cur = self.game.curriculum
            self._sync_every_step = cur.enabled and cur.by_games  # by games: the cone moves every step
        self.opponents = {s: frozen(self.algs[s].get_policy()) for s in SIDES}
        sp = cfg["selfplay"]
        self.mode = sp["mode"]
        self.pool = OpponentPool(sp["pool_size"], sp["latest_prob"], self.seed, sp["opponent_sampling"])
        self._tally: OutcomeTally | None = None  # pfsp: the learner's outcomes against this phase's snapshot
        for s in SIDES:
            self.pool.add(s, self.algs[s].get_policy(), "init")
        self.opponent_index = {s: 0 for s in SIDES}
        for s in SIDES:
            self.envs[s].opponent = self.opponent_fn(other_side(s))
        self.warmup = int(sp["warmup_iterations"]) if self.mode == "alternating" else 0
        self.phase = 0
        self.iter_in_phase = 0
        self.iterations = {s: 0 for s in SIDES}
        self.plan: dict | None = None  # phases x iterations of the run, kept for --resume
        self.writers: dict[str, SummaryWriter] = {}
        self.history: list[dict] = []  # one row per iteration: side, phase, success rate, ...
        self._returns: dict[str, torch.Tensor] = {}  # per side: each row's return of the game under way
        self.imitated = False  # the imitation stage (selfplay.imitation_iterations) has run
        self.imitation_opt = None  # its optimizer and teacher (pewarp.selfplay.imitation), made when first needed
        self.teacher = None
        self._teacher_loss = None  # selfplay.teacher_loss_coef: the term in the pursuers' PPO loss
        if self.algo == "ppo" and float(sp["teacher_loss_coef"]) > 0:
            self._teacher_loss = IM.attach_teacher_loss(self.algs["pursuer"], IM.teacher_of(self), cfg)
        self.opponent_slots: dict[str, list[int] | None] = {s: None for s in SIDES}  # pool_slots > 1: slot owners
        self.exploiter: dict | None = None  # the exploiter phase under way: {"side", "alg", "term"}
        self.exploiter_iterations = {s: 0 for s in SIDES}  # PPO iterations of each side's exploiters, all phases

    def _rank_rng(self) -> None:
        """Under torchrun, ranks other than 0 sample their actions (and mini-batches) from a torch stream of their
        own (``distributed.rank_seed`` of the seed this runner was built with), so that K ranks explore K ways."""
        if self.rank > 0:
            torch.manual_seed(D.rank_seed(self._seed_arg))

    def _sync_games_ended(self, base: torch.Tensor) -> None:
        """The curriculum's count of games ended: ``base`` (the count all ranks agree on) plus every rank's games
        ended since, summed over the ranks, on every rank (``base`` moves on to it)."""
        delta = D.all_reduce_sum(self._episodes - base)
        self._episodes.copy_(base + delta)
        base.copy_(self._episodes)

    # ------------------------------------------------------------------ opponents
    def anchor_groups(self, learner: str, prob: float, phase: int) -> list[tuple]:
        """The scripted opponents of ``learner`` for one phase (``mixing.anchor_groups``)."""
        return M.anchor_groups(self.cfg, learner, prob, phase, self.seed, self.num_games, self.game.num_pursuers,
                               self.device)

    def opponent_fn(self, side: str, anchors: list | None = None, slots=None):
        """The frozen ``side`` (its pool snapshot, or ``slots``), with ``anchors`` playing their rows."""
        model = self.opponents[side] if slots is None else slots
        return M.opponent_fn(model, self.cfg, anchors, self.envs[side].num_envs)

    def _pick_opponent(self, side: str) -> None:
        """Draw the opponent of ``side`` for this phase from the other side's pool: one snapshot, or with
        ``selfplay.pool_slots`` > 1 the owners of that many shares of the games (``OpponentPool.sample_slots``)."""
        other = other_side(side)
        slots = int(self.cfg["selfplay"]["pool_slots"])
        if slots > 1:
            self.opponent_slots[other] = self.pool.sample_slots(other, slots)
            idx = self.pool.latest(other)
        else:
            idx = self.pool.sample(other)
        self.opponent_index[other] = idx
        self.pool.load_into(other, idx, self.opponents[other])

    # ------------------------------------------------------------------ exploiters
    def _exploiter_learner(self, side: str):
        """A fresh learner of ``side`` for an exploiter phase (``selfplay.exploiter_iterations``), its weights drawn
        from a generator seeded by the run's seed and the phase (the same on a resume and on every rank), or with
        ``selfplay.exploiter_init: main`` a copy of the side's main learner; the pursuers' with the teacher's term."""
        with torch.random.fork_rng(devices=[self.device] if str(self.device).startswith("cuda") else []):
            torch.manual_seed(self.seed * 1000003 + 7919 * self.phase + 17)
            alg = build_learner(self.envs[side], self.cfg, self.device, D.multi_gpu_cfg())
        if self.cfg["selfplay"]["exploiter_init"] == "main":
            alg.get_policy().load_state_dict(self.algs[side].get_policy().state_dict())
            if hasattr(alg, "critic") and hasattr(self.algs[side], "critic"):
                alg.critic.load_state_dict(self.algs[side].critic.state_dict())
        if self.world > 1:
            alg.broadcast_parameters()
        term = None
        if side == "pursuer" and self.algo == "ppo" and float(self.cfg["selfplay"]["teacher_loss_coef"]) > 0:
            term = IM.attach_teacher_loss(alg, IM.teacher_of(self), self.cfg)
        return alg, term

    def _teacher_term(self, side: str):
        """The teacher's term in the loss of ``side``'s learner of this phase, or None."""
        if self.exploiter is not None and self.exploiter["side"] == side:
            return self.exploiter["term"]
        return self._teacher_loss if side == "pursuer" else None

    def _learner(self, side: str):
        """The learner of ``side`` that this phase trains: its exploiter during an exploiter phase, else its main."""
        if self.exploiter is not None and self.exploiter["side"] == side:
            return self.exploiter["alg"]
        return self.algs[side]

    # ------------------------------------------------------------------ training
    def writer(self, name: str) -> SummaryWriter | None:
        """The TensorBoard writer of a side (``pursuer``, ``evader``) or of its exploiters (``SIDE_exploiter``), its
        steps that learner's iterations."""
        if self.run_dir is None or not self.is_main:
            return None
        if name not in self.writers:
            side, _, xp = name.partition("_")
            step = (self.exploiter_iterations if xp else self.iterations)[side]
            self.writers[name] = SummaryWriter(os.path.join(self.run_dir, name), purge_step=step, flush_secs=10)
        return self.writers[name]

    def _rollout(self, sides: tuple[str, ...]) -> dict:
        """Collect one rollout; ``sides`` are the learners (one in alternating mode, two in simultaneous)."""
        T = self.cfg["train"]["num_steps_per_env"]
        for s in sides:  # each row's return so far, kept across rollouts (a game spans several)
            if s not in self._returns:
                self._returns[s] = torch.zeros(self.envs[s].num_envs, device=self.device)
        acc = {s: {"ret": self._returns[s],
                   "done_ret": torch.zeros((), device=self.device), "done_n": torch.zeros((), device=self.device),
                   "terms": torch.zeros(K.NUM_TERMS, device=self.device)} for s in sides}
        terms = {s: self._teacher_term(s) for s in sides}
        obs = {s: self.envs[s].get_observations() for s in sides}
        base = None if self._episodes is None else self._episodes.clone()  # agreed on by every rank
        with torch.inference_mode():
            for _ in range(T):
                for s in sides:  # the teacher's labels at the learner's states, stored with them
                    if terms[s] is not None:
                        IM.with_label(obs[s], terms[s].teacher)
                actions = {s: self._learner(s).act(obs[s]) for s in sides}
                first = sides[0]
                if len(sides) == 1:
                    out = {first: self.envs[first].step(actions[first])}
                else:
                    out = {first: self.envs[first].step(actions[first], opponent_actions=actions[sides[1]])}
                    out[sides[1]] = self.envs[sides[1]].collect()
                for s in sides:
                    o, rew, dones, extras = out[s]
                    if self.check_for_nan:
                        check_nan(o, rew, dones)
                    self._learner(s).process_env_step(o, rew * self.reward_scale, dones, extras)
                    a = acc[s]
                    a["ret"] += rew
                    d = dones.float()
                    a["done_ret"] += (a["ret"] * d).sum()
                    a["done_n"] += d.sum()
                    a["ret"] *= 1.0 - d
                    a["terms"] += torch.stack([extras["log"][f"/reward/{t}"] for t in K.TERMS])
                    obs[s] = o
                if self._tally is not None:
                    self._tally.update()
                if base is not None and self._sync_every_step:
                    self._sync_games_ended(base)
            if base is not None and not self._sync_every_step:
                self._sync_games_ended(base)
            for s in sides:
                self._learner(s).compute_returns(obs[s])
        out = {}
        for s in sides:
            ret, n, terms = acc[s]["done_ret"], acc[s]["done_n"], acc[s]["terms"]
            if self.world > 1:  # the returns and reward terms of every rank's games
                pack = D.all_reduce_sum(torch.cat([torch.stack([ret, n]), terms]))
                ret, n, terms = pack[0], pack[1], pack[2:]
            out[s] = {"mean_return": ret / n.clamp(min=1), "terms": terms / (T * self.world)}
        return out

    def _iteration(self, sides: tuple[str, ...]) -> dict:
        t0 = time.perf_counter()
        roll = self._rollout(sides)
        t1 = time.perf_counter()
        for s in sides:
            self._learner(s).train_mode()
        losses = {s: self._update(s) for s in sides}
        t2 = time.perf_counter()
        stats = self.game.read_stats(combine=D.all_reduce_sum if self.world > 1 else None)  # every rank's games
        cur = self.game.curriculum.values.numpy()
        row = {"phase": self.phase, "sides": sides, "stats": stats, "collect_s": t1 - t0, "update_s": t2 - t1,
               "steps_per_s": self.num_games * self.world * self.cfg["train"]["num_steps_per_env"] / (t2 - t0),
               "curriculum": {"L": float(cur[0]), "theta_deg": math.degrees(cur[1]), "tp": float(cur[2])}}
        for s in sides:
            xp = self.exploiter is not None and self.exploiter["side"] == s
            w = self.writer(f"{s}_exploiter" if xp else s)
            counter = self.exploiter_iterations if xp else self.iterations
            it = counter[s]
            alg = self._learner(s)
            mr = float(roll[s]["mean_return"])
            row[s] = {"iteration": it, "mean_return": mr, "losses": losses[s], "exploiter": xp}
            if w is not None:
                for k, v in losses[s].items():
                    w.add_scalar(f"Loss/{k}", v, it)
                w.add_scalar("Loss/learning_rate", alg.learning_rate, it)
                w.add_scalar("Policy/mean_std", float(alg.get_policy().output_std.detach().mean()), it)
                w.add_scalar("Train/mean_return", mr, it)
                for i, name in enumerate(K.TERMS):
                    w.add_scalar(f"Episode_Reward/{name}", float(roll[s]["terms"][i]), it)
                for k, v in stats.items():
                    if math.isfinite(float(v)):  # capture time and delta-v are NaN without captures
                        w.add_scalar(f"Game/{k}", float(v), it)
                for k, v in row["curriculum"].items():
                    w.add_scalar(f"Curriculum/{k}", v, it)
                w.add_scalar("Curriculum/progress", self.game.curriculum.progress(), it)
                w.add_scalar("Perf/game_steps_per_s", row["steps_per_s"], it)
                w.add_scalar("Perf/collection_time", t1 - t0, it)
                w.add_scalar("Perf/learning_time", t2 - t1, it)
                w.add_scalar("SelfPlay/phase", self.phase, it)
                w.add_scalar("SelfPlay/opponent_index", self.opponent_index[other_side(s)], it)
            counter[s] += 1
        self.history.append(row)
        return row

    def _update(self, side: str) -> dict:
        """One learner's update; the pursuers' with the teacher's term where selfplay.teacher_loss_coef is set (an
        exploiter's weighted by its own iterations)."""
        xp = self.exploiter is not None and self.exploiter["side"] == side
        term = self._teacher_term(side)
        if term is not None:
            it = self.iter_in_phase if xp else self.iterations["pursuer"]
            return IM.update_with_teacher(self._learner(side), term, IM.teacher_coef(self.cfg, it))
        return self._learner(side).update()

    def imitation_due(self) -> bool:
        """Whether the imitation stage (``selfplay.imitation_iterations``) is still to run: a fresh run only."""
        return (int(self.cfg["selfplay"]["imitation_iterations"]) > 0 and not self.imitated and self.phase == 0
                and self.iter_in_phase == 0 and self.iterations["pursuer"] == 0)

    def imitate(self, print_fn=None) -> list[dict]:
        """Run the imitation stage (``pewarp.selfplay.imitation.imitate``) and mark it done; ``learn`` calls it
        first when ``imitation_due``, the learning benchmark before ``learn`` to evaluate what it gave."""
        rows = IM.imitate(self, self.print if print_fn is None else print_fn)
        self.imitated = True
        return rows

    def schedule(self, phases: int, iterations: int) -> list[tuple[str, int, float]]:
        """The run's phases (``schedule``, the module function, of this runner's config)."""
        return schedule(self.cfg, phases, iterations)

    @staticmethod
    def phase_side(label: str) -> tuple[tuple[str, ...], bool]:
        """The learning sides of a phase label and whether it is an exploiter phase."""
        if label.startswith("exploiter:"):
            return (label.split(":", 1)[1],), True
        return {"both": SIDES, "warm-up": ("pursuer",)}.get(label, (label,)), False

    def learn(self, phases: int | None = None, iterations: int | None = None, callback=None) -> list[dict]:
        """Train up to ``phases`` self-play phases of ``iterations`` PPO iterations (defaults: the task's),
        after the warm-up (``selfplay.warmup_iterations``), with the exploiter phases that ``schedule`` inserts.
        ``callback(runner, row)`` runs after every iteration (the learning benchmark evaluates there); its time is
        not counted in the ETA."""
        tr = self.cfg["train"]
        P = int(phases or tr["phases"])
        Kit = int(iterations or tr["iterations"])
        self.plan = {"phases": P, "iterations": Kit, "warmup": self.warmup}
        plan = self.schedule(P, Kit)
        starts = [sum(k for _, k, _ in plan[:i]) for i in range(len(plan) + 1)]
        # the curriculum moves with the main learners' iterations: an exploiter phase holds it where it is
        main_starts = [sum(k for lb, k, _ in plan[:i] if not lb.startswith("exploiter:")) for i in range(len(plan) + 1)]
        save_every = tr["save_interval"]
        total = starts[-1]
        until = float(self.cfg["curriculum"]["until"])
        done0 = starts[min(self.phase, len(plan))] + self.iter_in_phase
        writes = self.run_dir is not None and self.is_main  # under torchrun rank 0 writes the run directory
        if writes:
            os.makedirs(self.run_dir, exist_ok=True)
        if self.imitation_due():
            self.imitate()
            if writes:
                self.save()
        t_start = time.perf_counter()
        while self.phase < len(plan):
            label, Kp, anchor_prob = plan[self.phase]
            sides, xp = self.phase_side(label)
            member = None
            if label != "both":
                learner, other = sides[0], other_side(sides[0])
                if xp:
                    if self.exploiter is None:  # (a resumed exploiter phase has its learner back already)
                        alg, term = self._exploiter_learner(learner)
                        self.exploiter = {"side": learner, "alg": alg, "term": term}
                    if self.iter_in_phase == 0:  # the exploited side's main policy of the moment, alone
                        idx = self.pool.latest(other)
                        self.opponent_index[other] = idx
                        self.pool.load_into(other, idx, self.opponents[other])
                        self._returns.pop(learner, None)
                    anchors = []
                    self.envs[learner].opponent = self.opponent_fn(other)
                else:
                    anchors = self.anchor_groups(learner, anchor_prob, self.phase)
                    if self.iter_in_phase == 0:  # (a resumed phase keeps the opponent it had)
                        self._pick_opponent(learner)
                        self._returns.pop(learner, None)  # games under way count from the phase's start
                    per = self.game.num_pursuers if other == "pursuer" else 1
                    slots, member = M.slot_policy(self.pool, other, self.opponent_slots[other], anchors,
                                                  self.opponents[other], self.num_games, per, self.device)
                    self.envs[learner].opponent = self.opponent_fn(other, anchors, slots)
                if self.pool.sampling == "pfsp" and not xp:  # (a resumed phase counts from the resume)
                    n_members = 1 if member is None else int(member.max()) + 1
                    self._tally = OutcomeTally(self.game, learner, anchors, member, n_members)
            while self.iter_in_phase < Kp:
                done = starts[self.phase] + self.iter_in_phase
                main_done = main_starts[self.phase] + (0 if xp else self.iter_in_phase)
                self.game.curriculum.set_progress(main_done / (until * main_starts[-1]))
                if xp and self._tally is None and self.pool.sampling == "pfsp" and 4 * (self.iter_in_phase + 1) > 3 * Kp:
                    # the main side's outcomes against the exploiter over the phase's last quarter: its PFSP prior
                    self._tally = OutcomeTally(self.game, other_side(sides[0]), [])
                row = self._iteration(sides)
                if label == "warm-up" and self.iter_in_phase < int(self.cfg["selfplay"]["imitation_dagger_iterations"]):
                    err = IM.dagger_step(self)
                    w = self.writer("pursuer")
                    if w is not None:
                        w.add_scalar("Imitation/dagger_action_error", err, self.iterations["pursuer"] - 1)
                self.iter_in_phase += 1
                if callback is not None:
                    t_cb = time.perf_counter()
                    callback(self, row)
                    t_start += time.perf_counter() - t_cb
                if writes and self.iter_in_phase % save_every == 0 and self.iter_in_phase < Kp:
                    self.save()
                done += 1
                per_it = (time.perf_counter() - t_start) / max(done - done0, 1)
                st = row["stats"]
                c = row["curriculum"]
                self.print(
                    f"[phase {self.phase + 1}/{len(plan)} {label.replace('exploiter:', 'x-'):>7}] it "
                    f"{self.iter_in_phase:>3}/{Kp} ({done}/{total}) | "
                    f"{row['steps_per_s']:>9,.0f} game-steps/s | success {st['success_rate']:.3f} "
                    f"(collision {st['rate_collision']:.3f}, keep-in {st['rate_keepin']:.3f}) | "
                    f"return {row[sides[0]]['mean_return']:8.2f} | L {c['L']:.1f} th {c['theta_deg']:.1f} "
                    f"tp {c['tp']:.0f} | ETA {IM.fmt_time(per_it * (total - done))}",
                    flush=True,
                )
            if label != "both":
                self._end_phase(sides[0], label, xp)
            self.phase += 1
            self.iter_in_phase = 0
            if writes:
                # the phase's snapshot first: a run killed between the two redoes the phase end and rewrites it
                self.save(os.path.join(self.run_dir, f"phase_{self.phase - 1:03d}.pt"))
                self.save()
        for w in self.writers.values():
            w.flush()
        return self.history

    def _end_phase(self, learner: str, label: str, xp: bool) -> None:
        """A phase's end: the PFSP outcomes into the pool, the learner's snapshot into its pool."""
        other = other_side(learner)
        results = []
        if self._tally is not None:
            results = self._tally.results()
            if self.world > 1:  # every rank's games against the snapshots
                flat = torch.tensor([x for r in results for x in r], dtype=torch.int64, device=self.device)
                flat = D.all_reduce_sum(flat).tolist()
                results = list(zip(flat[0::2], flat[1::2]))
            self._tally = None
        if xp:
            alg = self.exploiter["alg"]
            self.pool.add(learner, alg.get_policy(), f"exploiter{self.phase}", kind="exploiter")
            if results and results[0][1]:  # the main side's wins against the exploiter just added
                self.pool.record(learner, len(self.pool.snapshots[learner]) - 1, *results[0])
            self.exploiter = None
            return
        owners = self.opponent_slots[other]
        distinct = sorted(set(owners)) if owners is not None else [self.opponent_index[other]]
        for idx, (wins, games) in zip(distinct, results):
            if games:
                self.pool.record(other, idx, wins, games)
        self.opponent_slots[other] = None
        self.pool.add(learner, self.algs[learner].get_policy(), "warmup" if label == "warm-up" else f"phase{self.phase}")

    def close(self) -> None:
        for w in self.writers.values():
            w.close()
        self.writers.clear()
