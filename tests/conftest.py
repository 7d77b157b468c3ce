"""Shared fixtures: the FMUs built once per test session, and a small fmpy host with a message log."""

import ctypes

import pytest
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Fatal)

from wmr_cosim.components.build import build_all, fmu_path


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus")
    build_all(out)
    return out


class Host:
    """Instantiates FMUs with fmpy and keeps every message their FMI logger sends."""

    def __init__(self, tmp):
        self.tmp = tmp
        self.messages = []
        self._unzipped = {}
        self._slaves = []

        def log(env, instance, status, category, message):
            self.messages.append((instance.decode(), status, message.decode()))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def instantiate(self, fmu, name, real=None, integer=None, initialize=True):
        fmu = str(fmu)
        if fmu not in self._unzipped:
            self._unzipped[fmu] = (extract(fmu, unzipdir=str(self.tmp / f"u{len(self._unzipped)}")),
                                   read_model_description(fmu))
        unzipdir, md = self._unzipped[fmu]
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=name)
        slave.instantiate(loggingOn=True, callbacks=self.callbacks)
        slave.vr = {v.name: v.valueReference for v in md.modelVariables}
        self._slaves.append(slave)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        if real:
            slave.setReal([slave.vr[k] for k in real], list(real.values()))
        if integer:
            slave.setInteger([slave.vr[k] for k in integer], list(integer.values()))
        if initialize:
            slave.exitInitializationMode()
        return slave

    def text(self):
        return "\n".join(m for _, _, m in self.messages)

    def close(self):
        # After a fatal status no call is safe on a pythonfmu 0.7 instance, fmi2FreeInstance
        # included: the error path already released the slave's Python objects and the
        # destructor releases them again (a use after free that crashes the process or not,
        # depending on the heap).  Such instances are left to the process exit.
        fatal = {instance for instance, status, _ in self.messages if status == fmi2Fatal}
        for s in self._slaves:
            if s.instanceName not in fatal:
                s.freeInstance()


@pytest.fixture
def host(tmp_path):
    h = Host(tmp_path)
    yield h
    h.close()


def get(slave, *names):
    return slave.getReal([slave.vr[n] for n in names])


def set_(slave, **values):
    slave.setReal([slave.vr[n] for n in values], list(values.values()))
