"""A bare FMI 3.0 ctypes host for lifecycle tests, run in a child process.

``python fmi3_misuse_host.py SCENARIO DIR MODEL TOKEN COUNT`` with DIR the
unzipped FMU; prints one JSON line:

* ``cycles``: COUNT instantiate / initialise / step / free cycles; the
  resident memory before and after (``/proc/self/statm``);
* ``unfreed-states``: COUNT FMU states taken and never freed, then exit.
"""

from __future__ import annotations

import ctypes
import json
import os
import sys
from pathlib import Path

LOG = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
MESSAGES: list[str] = []


@LOG
def _log(env, status, category, message):
    MESSAGES.append(message.decode("utf-8", "replace"))


def rss_kib() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def main(scenario, folder, model, token, count) -> None:
    folder = Path(folder)
    lib = ctypes.CDLL(str(folder / "binaries" / "x86_64-linux" / f"{model}.so"))
    lib.fmi3InstantiateCoSimulation.restype = ctypes.c_void_p
    lib.fmi3InstantiateCoSimulation.argtypes = [
        ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_bool, ctypes.c_bool,
        ctypes.c_bool, ctypes.c_bool, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p, LOG,
        ctypes.c_void_p]
    for name in ("fmi3FreeInstance", "fmi3ExitInitializationMode", "fmi3Terminate"):
        getattr(lib, name).argtypes = [ctypes.c_void_p]
    lib.fmi3EnterInitializationMode.argtypes = [ctypes.c_void_p, ctypes.c_bool, ctypes.c_double,
                                                ctypes.c_double, ctypes.c_bool, ctypes.c_double]
    lib.fmi3SetFloat64.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t,
                                   ctypes.c_void_p, ctypes.c_size_t]
    lib.fmi3DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                               ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                               ctypes.c_void_p]
    lib.fmi3GetFMUState.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    resources = (str(folder / "resources") + os.sep).encode()

    def new():
        c = lib.fmi3InstantiateCoSimulation(b"i", token.encode(), resources, False, True,
                                            False, False, None, 0, None, _log, None)
        if not c:
            raise SystemExit(f"instantiation failed: {MESSAGES[-3:]}")
        if (lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0)
                or lib.fmi3ExitInitializationMode(c)):
            raise SystemExit(f"initialisation failed: {MESSAGES[-3:]}")
        return c

    flags = (ctypes.c_bool * 3)()
    last = ctypes.c_double()
    out = {"scenario": scenario}
    if scenario == "cycles":
        vr = (ctypes.c_uint32 * 2)(0, 1)
        val = (ctypes.c_double * 2)(1e-3, 2e-3)
        for phase in ("warm-up", "measured"):
            if phase == "measured":
                before = rss_kib()
            for _ in range(count if phase == "measured" else 100):
                c = new()
                for j in range(3):
                    if (lib.fmi3SetFloat64(c, vr, 2, val, 2)
                            or lib.fmi3DoStep(c, j * 1e-3, 1e-3, True, ctypes.byref(flags, 0),
                                              ctypes.byref(flags, 1), ctypes.byref(flags, 2),
                                              ctypes.byref(last))
                            or last.value != (j + 1) * 1e-3):
                        raise SystemExit(f"step failed: {MESSAGES[-3:]}")
                lib.fmi3Terminate(c)
                lib.fmi3FreeInstance(c)
        out.update(cycles=count, rss_before_kib=before, rss_after_kib=rss_kib())
    elif scenario == "unfreed-states":
        c = new()
        for _ in range(count):
            state = ctypes.c_void_p()
            if lib.fmi3GetFMUState(c, ctypes.byref(state)) != 0:
                raise SystemExit("fmi3GetFMUState failed")
        lib.fmi3FreeInstance(c)
        out["states"] = count
    else:
        raise SystemExit(f"unknown scenario {scenario!r}")
    print(json.dumps(out))


if __name__ == "__main__":
    scenario, folder, model, token, count = sys.argv[1:6]
    main(scenario, folder, model, token, int(count))
