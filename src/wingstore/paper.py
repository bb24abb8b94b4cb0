"""Every number Tang & Dowell (2006) report, and the study points they use — in one place.

Tang, D. and Dowell, E. H., "Flutter and Limit-Cycle Oscillations for a Wing-Store
Model with Freeplay", J. Aircraft 43(2), 2006.  Nothing here is computed: these are
the paper's printed values (and the paper's experiment), the references every
comparison of ``wingstore reproduce`` and ``docs/validation.md`` is made against.
The study points (store spans, gaps, speed ratios, initial conditions, the cases of
the figures) are named here so that the studies select them by name, never by float
equality, and so that they are written once: the defaults of ``config.Sweep`` and
the report's figures take them from here.

This module is plain data at the bottom of the package's imports: it imports nothing
of the package (``wingstore.config`` builds its :class:`~wingstore.config.InitialCondition`
objects from :data:`INITIAL_CONDITION_VALUES`).
"""

from __future__ import annotations

__all__ = [
    "PLATE_FREQUENCIES_HZ", "STORE_PITCH_FREQUENCY_HZ", "FLUTTER_SPEED", "FLUTTER_SPEED_EXPERIMENT",
    "SPAN_OF_MIN_FLUTTER_SPEED", "SPAN_OF_MAX_FLUTTER_SPEED", "REST_ANGLE_DEG", "UP_OVER_UF", "GAPS",
    "JUMP_SPEED_RATIO_068", "LCO_FREQUENCY_068_AT_122", "BETA0_JUMP_DEG", "EXPERIMENT_LCO", "STORE_SPANS",
    "SPEED_RATIOS", "RECORD_LENGTH_S", "INITIAL_CONDITION_VALUES",
    "HISTORY_FIGURES", "EXPERIMENT_FIGURES", "AMPLITUDE_FIGURES", "INITIAL_CONDITION_FIGURES",
    "ACCELERATION_FIGURES", "EXPERIMENT_STORE_SPAN", "BETA0_STUDY", "REST_ANGLE_STUDY",
]

# --- the paper's numbers ------------------------------------------------------------------------

#: plate-alone natural frequencies from ANSYS (section IV) [Hz]
PLATE_FREQUENCIES_HZ = (4.39, 17.84, 20.62, 42.21, 51.87)
#: store pitch natural frequency (sections IV and V) [Hz]
STORE_PITCH_FREQUENCY_HZ = 14.63
#: linear flutter speed [m/s] by store span y_s/c (Fig. 4, section IV.B; 0.68: U_f = 30/1.22)
FLUTTER_SPEED = {0.29: 20.0, 0.68: 24.6}
#: measured flutter speed at y_s/c = 0.68 (section V) [m/s]
FLUTTER_SPEED_EXPERIMENT = 24.4
#: y_s/c of the minimum and maximum flutter speed (Fig. 4a)
SPAN_OF_MIN_FLUTTER_SPEED = 0.28
SPAN_OF_MAX_FLUTTER_SPEED = 0.53
#: freeplay rest angle of the store [deg] by gap ratio d (Fig. 6a, I.C.2/3 notes)
REST_ANGLE_DEG = {0.5: 0.428, 1.0: 0.856, 1.5: 1.28, 2.0: 1.71}
#: the nonlinear study's gap ratios d = δ/h
GAPS = (0.0, 0.5, 1.0, 1.5, 2.0)
#: transition velocity Up/Uf by store span, one value per gap of ``GAPS`` (Figs. 8–10, 17)
UP_OVER_UF = {0.42: (1.0, 1.06, 1.08, 1.09, 1.095), 0.55: (1.0, 1.18, 1.22, 1.45, 1.8),
              0.68: (1.0, 1.077, 1.09, 1.17, 1.16)}
#: U/Uf of the amplitude jump at y_s/c = 0.68, by gap (Fig. 10)
JUMP_SPEED_RATIO_068 = {0.5: 1.22, 1.0: 1.54}
#: LCO frequency at y_s/c = 0.68, U/Uf = 1.22, by gap [Hz] (Fig. 16b)
LCO_FREQUENCY_068_AT_122 = {0.0: 9.22, 0.5: 10.37, 2.0: 10.37}
#: interval of β(0) [deg] in which the LCO jumps at 26 m/s, y_s/c = 0.68, by gap (Fig. 21)
BETA0_JUMP_DEG = {0.5: (0.47, 0.55), 1.0: (0.95, 1.2)}
#: the experiment at y_s/c = 0.68 (section V): LCO frequencies at 26.3 m/s, d = 0.5 [Hz]
EXPERIMENT_LCO = {"speed_m_s": 26.3, "gap_ratio": 0.5, "measured_hz": 8.8, "theory_hz": 10.0,
                  "flutter_speed_m_s": FLUTTER_SPEED_EXPERIMENT}

# --- the paper's study points --------------------------------------------------------------------

#: the four store locations of the nonlinear study (section IV.B)
STORE_SPANS = (0.29, 0.42, 0.55, 0.68)

#: the nonlinear study's speeds: 30 values of U/Uf from 0.5 to 1.5, evenly spaced (Figs. 5, 8–10, 17–20)
SPEED_RATIOS = tuple(round(0.5 + (1.5 - 0.5) * k / 29, 6) for k in range(30))

#: the paper's record length: 10 s of simulated time per case [s]
RECORD_LENGTH_S = 10.0

#: I.C.1–3 (section IV.B.3) as the keys of :class:`wingstore.config.InitialCondition`.  A modal model
#: cannot make the plate "zero elsewhere": I.C.1 gives the first plate mode the tip displacement
#: w(0)/h = 0.001 (docs/model.md).  ``InitialCondition.paper(n)`` builds them.
INITIAL_CONDITION_VALUES = {
    1: {"tip_over_h": 0.001, "beta_deg": 0.0, "name": "IC1"},
    2: {"tip_over_h": 0.0, "beta_deg": 0.5, "name": "IC2"},
    3: {"tip_over_h": 0.0, "beta_deg": 1.0, "name": "IC3"},
}


# The deprecated spellings ``initial_condition(n)`` and ``INITIAL_CONDITIONS`` (``docs/conventions.md``) build
# configuration objects, which this module must not import: ``wingstore.config.compat`` defines them and sets them
# on this module when the configuration package is imported (importing any part of wingstore does that first).


#: (figure, store span, U/Uf, gaps) of the paper's time-history figures (all I.C.1)
HISTORY_FIGURES = (
    (6, 0.29, 0.5, (0.0, 0.5, 1.0, 2.0)),
    (7, 0.29, 0.9, (0.0, 0.5, 1.0, 2.0)),
    (11, 0.29, 1.1, (0.0, 0.5, 1.0, 2.0)),
    (12, 0.29, 1.3, (0.0, 0.5, 1.0, 2.0)),
    (13, 0.68, 0.23, (0.0, 0.5, 1.0, 2.0)),
    (14, 0.68, 1.05, (0.0, 0.5, 1.0, 2.0)),
    (15, 0.68, 1.2, (0.5,)),
    (16, 0.68, 1.22, (0.0, 0.5, 2.0)),
)

#: (figure, store span, U [m/s], gap, initial condition) of the theory-vs-experiment histories (Figs. 23–24)
EXPERIMENT_FIGURES = (
    (23, 0.68, 26.3, 0.5, 2),
    (24, 0.68, 25.98, 1.0, 3),
)

#: Fig. 21: β(0) (all else zero) swept over [0, 2] deg at 26 m/s, y_s/c = 0.68, d = 0.5 and 1.0
BETA0_STUDY = {"store_span": 0.68, "speed_m_s": 26.0, "gaps": (0.5, 1.0), "beta0_range_deg": (0.0, 2.0)}

#: the rest angles are read at y_s/c = 0.29, U/Uf = 0.5, I.C.1 (Fig. 6a)
REST_ANGLE_STUDY = {"store_span": 0.29, "speed_ratio": 0.5, "ic": 1}

#: (figure, store span) of the LCO amplitude figures against U/Uf, one per store location (Figs. 5, 8–10)
AMPLITUDE_FIGURES = ((5, 0.29), (8, 0.42), (9, 0.55), (10, 0.68))

#: (figure, store span, gap) of the amplitude figures of I.C.1–3 against U (Figs. 18–20)
INITIAL_CONDITION_FIGURES = ((18, 0.68, 0.0), (19, 0.68, 0.5), (20, 0.68, 1.0))

#: (figure, store span, gaps) of the acceleration rms figures against U, I.C.1–3 (Figs. 25–26)
ACCELERATION_FIGURES = ((25, 0.68, (0.0,)), (26, 0.68, (0.5, 1.0)))

#: the store location of the experiment (section V)
EXPERIMENT_STORE_SPAN = 0.68
