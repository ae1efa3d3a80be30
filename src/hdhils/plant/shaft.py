"""Torsional shafts and springs (Kokujikan No. 281, Ch.1 §6-4 (2), §10-8).

The drive shaft, propeller shaft and clutch torsion spring are spring-dampers between the two
inertias they join: T = k * (phi_1 - phi_2) + c * (omega_1 - omega_2), with the stiffness k
[Nm/rad] and attenuation coefficient c [Nms/rad] of the parameter set (§10-8: 5000 / 300 for the
drive shaft, 60000 / 40 for the propeller shaft, 2000 / 20 for the clutch spring).
"""
from __future__ import annotations


from hdhils.kernel import inlined


@inlined
def shaft_torque_nm(twist_rad, omega_in_rad_s, omega_out_rad_s, stiffness_nm_rad, damping_nms_rad):
    """T = k * twist + c * (omega_in - omega_out), positive from the input to the output side."""
    return stiffness_nm_rad * twist_rad + damping_nms_rad * (omega_in_rad_s - omega_out_rad_s)
