"""Numbers printed in the thesis that hand_ocp's results are compared with (not model inputs).

Model inputs taken from publications live in :mod:`hand_ocp.model.tables`; these are the
thesis' own *results*, kept to print beside ours.
"""

from __future__ import annotations

from types import MappingProxyType

#: Thesis §2.3.2, peak-to-peak link torque of the Eq 2.34 motion at the MCP, N·m.
THESIS_LINK_PTP_MCP = MappingProxyType({"index": 0.013, "middle": 0.017, "ring": 0.013, "little": 0.007})
#: Thesis §2.3.2, peak-to-peak link torque of the middle finger, N·m.
THESIS_LINK_PTP_MIDDLE = MappingProxyType({"mcp_flex": 0.017, "pip_flex": 0.006, "dip_flex": 0.001})
#: Thesis §2.3.2, maximal damping torque of the index finger, N·m.
THESIS_DAMPING_MAX_INDEX = MappingProxyType({"mcp_flex": 0.14, "pip_flex": 0.05, "dip_flex": 0.02})
#: Thesis §2.3.2, magnitude of the stiffness torque of the index MCP at 90° flexion, N·m.
THESIS_STIFFNESS_MCP_90 = 0.151
#: Thesis Table 3.5, tendon slack lengths of the index paths, mm.
THESIS_TABLE_3_5_SLACK_MM = MappingProxyType({"FDS2": 318, "FDP2": 335, "EDC2": 381, "EIP": 215, "DI1-I": 10, "DI1-T": 35, "PI1": 28, "LU1": 37})

#: Thesis §3.3.2 text on Fig 3.30 (index MCP F/E): peak activations and the muscle torque range, N·m.
THESIS_FIG_3_30 = MappingProxyType({"flexor_peak_u": 0.1, "extensor_peak_u": 0.6, "torque_min": -0.26, "torque_max": 0.14})

#: Eq 3.17 (q1..q5 thumb, q7-q8 index MCP): joint -> (amplitude °, offset °), q = A sin(2t) + B.
EQ_3_17 = MappingProxyType({
    "thumb_cmc_abd": (20.0, 0.0),
    "thumb_cmc_flex": (10.0, 0.0),
    "thumb_mcp_abd": (20.0, 0.0),
    "thumb_mcp_flex": (30.0, 30.0),
    "thumb_ip_flex": (35.0, 25.0),
    "index_mcp_abd": (25.0, 25.0),
    "index_mcp_flex": (45.0, 45.0),
})  # fmt: skip
