"""Shared fixtures: the robot backends (native build through cffi, real AVR image in simavr)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
AVR_ELF = REPO / "build" / "avr" / "sur.elf"

os.environ.setdefault("COLUMNS", "100")
os.environ.setdefault("NO_COLOR", "1")


def _native():
    from hil.backends.native import NativeSim
    return NativeSim()


def _avr():
    from hil.backends.avr import AvrSim
    if not AVR_ELF.exists():
        raise FileNotFoundError(f"{AVR_ELF} is missing: run `make firmware` (make test does)")
    return AvrSim(AVR_ELF)


BACKENDS = {"native": _native, "avr": _avr}


def _powered(kind: str):
    r = BACKENDS[kind]()
    r.kind = kind
    return r


@pytest.fixture(params=[pytest.param("native", marks=pytest.mark.native),
                        pytest.param("avr", marks=pytest.mark.avr)])
def robot(request):
    """A freshly powered robot with an erased EEPROM, on each backend."""
    r = _powered(request.param)
    yield r
    r.close()


@pytest.fixture
def live_robot(robot):
    """(robot, /dev/pts/N): a robot on each backend with USART0 on a pty, running in the
    background paced to the wall clock, as a person's `sur` or MAVProxy meets it."""
    port = robot.open_pty(0)
    robot.start(pace=1.0)
    yield robot, port
    robot.stop()


@pytest.fixture
def native_robot():
    r = _powered("native")
    yield r
    r.close()


@pytest.fixture
def avr_robot():
    r = _powered("avr")
    yield r
    r.close()
