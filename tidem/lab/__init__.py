"""Lab tests in silico: servo-controlled walls, measures, test protocols.

* :mod:`.specimen`: the walls around a sample (box, cylinder) and its shape now;
* :mod:`.servo`: stress-controlled walls (seed 001 eq. 9-14), run in the step kernel;
* :mod:`.measures`: stresses, strains, coordination, porosity, fabric, inertial number
  (pure numpy: importing it does not start the compute backend);
* :mod:`.protocol`: a test as a state machine of phases, with history and snapshots;
* :mod:`.biaxial`: compression under a servo-held confinement (any specimen), the 2D biaxial test;
* :mod:`.triaxial`: the 3D triaxial test (cylinder or cube, rigid or soft membrane, unload-reload);
* :mod:`.oedometer`: confined compression in a rigid ring, load - unload - reload stages;
* :mod:`.cyclic`: cyclic triaxial loading (seed 003 §2.4: stress level, amplitude, cycles);
* :mod:`.crushing`: single-particle (cluster) crushing between platens, Marsal's test.

Samples are made by :mod:`tidem.generate.prep`.
"""

_EXPORTS = {"Biaxial": "biaxial", "AxialCompression": "biaxial", "LabTest": "protocol", "Phase": "protocol",
            "ProtocolError": "protocol", "consolidation_phase": "protocol", "Servo": "servo",
            "ALPHA": "servo", "BoxSpecimen": "specimen", "CylinderSpecimen": "specimen",
            "Triaxial": "triaxial", "use_membrane": "triaxial", "failure_envelope": "triaxial",
            "Oedometer": "oedometer", "Cyclic": "cyclic", "cycle_stresses": "cyclic",
            "CrushingTest": "crushing", "PeakDrop": "crushing", "crushing_load": "crushing",
            "arrange": "crushing"}


def __getattr__(name):
    # the servo imports Taichi; keep `tidem.lab.measures` light
    if name in _EXPORTS:
        from importlib import import_module

        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'tidem.lab' has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
