"""Estimation core (thesis Chapter 4 §4.3, §4.6 and §3.4.2): pure numpy, SI units, radians.

Modules (import them directly; this package imports nothing heavy on purpose):

* ``kinematics``   UAV 3D discrete-time airplane model (4.2)–(4.4) = (3.20)–(3.22),
                   bounds (4.5)–(4.6), flyable-region quantities (4.7)–(4.12), batch propagation.
* ``motion``       CV / CA / CT transition and process-noise matrices, jammer oval racetrack.
* ``trajectories`` maneuvering target trajectories (chosen here, recorded as data).
* ``measurement``  active radar (range, azimuth, elevation) and passive AOA models, Jacobians,
                   the §4.6 radar FOV, false alarms.
* ``detection``    jammer-to-target-LOS angle θ and the Pd models (4.33)–(4.35).
* ``irf``          information reduction factor r(Pd, clutter density), tabulated by numerical
                   integration and interpolated.
* ``pcrlb``        PCRLB recursion (4.16)–(4.18), multi-UAV FIM sum, predictive PCRLB for a batch
                   of candidate control / mode sequences, RHC objective (4.20)–(4.21).
* ``filters``      EKF and IMM (CV / CA / CT), vectorized over tracks.
* ``association``  gating and IPDA (PDA as its special case) in clutter.
* ``track_logic``  M-of-N initiation / confirmation / deletion and the track-loss criterion.
* ``fusion``       track-to-track fusion (information sum, covariance intersection).
* ``track_manager`` single-radar IMM-IPDA multitarget track management with M-of-N logic.
* ``predictive``   predictive P_d for candidate batches (FOV, (4.33)–(4.35), anti-jamming after
                   passive steps) and the PCRLB objective term of a candidate batch.
* ``kinematics_casadi`` CasADi-symbolic twin of (4.2)–(4.4) (imports casadi; not imported here).

(``fim`` — static sensor-placement FIMs of §3.3 — is maintained separately.)

State vectors use the per-axis ordering of the thesis's jammer state (§4.3):
``[x, vx, ax, y, vy, ay, z, vz, az]`` (9-D) or ``[x, vx, y, vy, z, vz]`` (6-D).
"""

from __future__ import annotations
