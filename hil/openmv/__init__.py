"""OpenMV 4.8 emulation for CPython: the modules the camera scripts import.

``sensor``, ``image``, ``time``, ``pyb`` and ``machine`` here carry OpenMV's names and
semantics for what ``firmware/openmv`` uses. They become importable under those names only
inside :mod:`hil.openmv.board` (a script runs with its own import function), never globally:
``import time`` elsewhere is still the standard library. ``stubs/`` holds their ``.pyi``.
"""
