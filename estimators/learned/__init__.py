"""Learned estimators: datasets from the simulator, torch models, and their evaluation.

``features`` and ``dataset`` are numpy only; torch is imported by ``models`` (the only place
in the project that imports it).
"""
