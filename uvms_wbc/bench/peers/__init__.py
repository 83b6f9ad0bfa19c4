"""The peers our solvers are measured against, each solving the same problem from the same inputs.

Strict cascade (HWBC's problem, paper (42)): levels ``lower_k <= J_k zeta <= upper_k`` under hard variable
bounds, level k minimising its slack over what the levels above leave, then the minimum-norm point.

- :mod:`.qpsolvers_cascade`: the textbook cascade, one QP per level plus the final one, each posed in numpy
  and sent through :func:`qpsolvers.solve_qp` to a chosen back-end.
- :mod:`.casadi_cascade`: the same cascade as one CasADi function (the paper's tool).
- :mod:`.daqp_hierarchy`: DAQP's own hierarchical (lexicographic) mode, the whole cascade in one C call.

Weighted IK (OWBC's problem): :mod:`.pink_ik`, Pink's ``solve_ik`` on the same Pinocchio model with its own
tasks standing for ours.

Each peer keeps counting its failures (``failures``) and holds its previous answer on one, so a failed
solve is still timed and reported, never hidden (:class:`.CascadePeer`, in :mod:`.common` with the back-ends
tried). :func:`.peer_availability` (:mod:`.availability`) says which peers can run here, and why not.

Every name above is importable from this package itself.
"""

from uvms_wbc.bench.peers.availability import peer_availability as peer_availability
from uvms_wbc.bench.peers.casadi_cascade import CasadiCascade as CasadiCascade
from uvms_wbc.bench.peers.common import CASADI_PLUGINS as CASADI_PLUGINS
from uvms_wbc.bench.peers.common import QPSOLVERS_BACKENDS as QPSOLVERS_BACKENDS
from uvms_wbc.bench.peers.common import CascadePeer as CascadePeer
from uvms_wbc.bench.peers.daqp_hierarchy import DaqpHierarchy as DaqpHierarchy
from uvms_wbc.bench.peers.pink_ik import PinkIK as PinkIK
from uvms_wbc.bench.peers.qpsolvers_cascade import QpsolversCascade as QpsolversCascade
