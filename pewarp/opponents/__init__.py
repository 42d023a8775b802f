"""Reference opponents that need no training: batched torch policies on the observation.

Each maker takes the task config and returns a callable ``obs -> actions`` with the interface of a
frozen actor: ``obs`` is the TensorDict of one side (``pewarp.rl.vecenv.observation_view``; only the
"policy" group is read) and the result is float32 ``[rows, 3]`` normalized control, every row of
norm <= 1 (the engine multiplies by u_max and norm-clips).

Everything is read from the observation by the named views of ``_Layout``, placed by the layout table
(``pewarp.game.layout``, which the kernel's ``obs_value`` writes):

* the pursuer slots first: slot k's position and velocity relative to the evader, scaled by
  ``1 / pos_scale`` and ``1 / vel_scale``; a pursuer's row lists itself first (k = 0), then the
  other pursuers in cyclic order; the evader's row lists pursuers 0..n-1;
* then the evader's keep-in offset (orbit: offset from its unforced reference trajectory over the
  keep-in radius; drone: offset from the arena centre over the half extents), the evader's velocity
  ``/ vel_scale``, the time left (fraction), L ``/ pos_scale``, theta [rad] and the cone axis (unit
  vector, in the evader frame);
* in the drone's arena the agent's own arena offset, and with obstacles the vector to the nearest
  obstacle surface and its distance (``/ pos_scale``).

The pursuer's row of game g and pursuer i is row ``g n + i``; CW guidance spreads a team's aim points
by ``i = row % n``, pure pursuit (the drone tasks' imitation teacher) away from the team's centroid,
from the observation alone (``aim_points``).

Orbit (kernel units km, s, km/s; the CW model of ``pewarp.dynamics.orbit``):

* ``cw_guidance_pursuer``: CW two-impulse targeting, re-planned at every decision. For transfer
  times T in ``transfer_steps`` decisions it solves the CW STM ``r(T) = Phi_rr r + Phi_rv (v + dv)``
  for the first impulse ``dv`` that brings the pursuer (relative to the evader) to an aim point
  on the cone axis at ``aim_frac * L`` (offset sideways per pursuer); it takes the shortest T whose
  impulse fits ``dv_max`` (else the cheapest one) and clips. The second impulse (arrival) is never
  fired as such: the re-plan at the next decision subsumes it.
* ``flee_evader``: flies away from the nearest pursuer under velocity control; the outward part is removed and an
  inward push added as the keep-in offset grows past ``margin`` (works for the orbit's sphere and
  the drone's box, the offset is per component in units of the zone).

Drone (m, s, m/s, acceleration control):

* ``pure_pursuit_pursuer``: steer the velocity towards an aim point ``aim_frac * L`` behind the
  evader along the cone axis (tail chase), at ``speed`` relative to the evader's velocity, with a
  proportional acceleration command; among obstacles it also avoids the spheres, the arena's faces and
  the evader's safety sphere.
* ``flee_evader`` as above (the ground is the lower face of the box).
* ``charge_evader``: flies at the nearest pursuer and stands off just outside its safety sphere, sliding round it
  (what a fresh evader learned against the filtered learned pursuers; a pursuer anchor).

``idle`` holds still (zero control), for either side and domain.

The package: ``common`` (the observation's views), ``cw``, ``pursuit``, ``flee``, ``charge`` (the laws) and ``specs``
(names and specs); the names below are its interface.
"""

from pewarp.opponents.charge import charge_evader
from pewarp.opponents.common import Policy, aim_points
from pewarp.opponents.cw import cw_blocks, cw_guidance_pursuer
from pewarp.opponents.flee import flee_evader, idle
from pewarp.opponents.pursuit import brake_and_slide, pure_pursuit_pursuer
from pewarp.opponents.specs import (REFERENCE, imitation_teacher, make_reference, reference_from_spec, reference_pursuer,
                                    reference_spec, scaled)

__all__ = ["REFERENCE", "Policy", "aim_points", "brake_and_slide", "charge_evader", "cw_blocks", "cw_guidance_pursuer",
           "flee_evader", "idle", "imitation_teacher", "make_reference", "pure_pursuit_pursuer", "reference_from_spec", "reference_pursuer",
           "reference_spec", "scaled"]
