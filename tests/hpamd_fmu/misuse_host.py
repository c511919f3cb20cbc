"""A bare ctypes FMI 2.0 host that misuses an FMU, run in a child process by the tests.

    python misuse_host.py SCENARIO UNZIPPED_DIR MODEL_IDENTIFIER GUID [COUNT]

Scenarios (each prints one JSON line; a crash shows as the child's exit status):

* ``garbage-state``: deserialise garbage, truncated and foreign bytes, then free;
* ``unknown-vr``: get and set unknown value references, then free;
* ``unfreed-states``: COUNT FMU states taken and never freed, then exit;
* ``cycles``: COUNT instantiate / initialise / step / free cycles; the
  resident memory before and after (``/proc/self/statm``).
"""

from __future__ import annotations

import ctypes
import json
import os
import sys
from pathlib import Path

LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int,
                          ctypes.c_char_p, ctypes.c_char_p)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ctypes.c_void_p),
                ("freeMemory", ctypes.c_void_p), ("stepFinished", ctypes.c_void_p),
                ("componentEnvironment", ctypes.c_void_p)]


MESSAGES: list[str] = []


@LOGGER
def _log(env, name, status, category, message):
    MESSAGES.append(message.decode("utf-8", "replace"))


def rss_kib() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def main(argv) -> int:
    scenario, folder, model, guid = argv[1:5]
    count = int(argv[5]) if len(argv) > 5 else 1
    lib = ctypes.CDLL(str(Path(folder) / "binaries" / "linux64" / f"{model}.so"))
    vp, u32p, dbl = ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint32), ctypes.c_double
    lib.fmi2Instantiate.restype = vp
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                                    ctypes.c_char_p, ctypes.POINTER(Callbacks), ctypes.c_int,
                                    ctypes.c_int]
    lib.fmi2FreeInstance.argtypes = [vp]
    for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                 "fmi2Terminate"):
        getattr(lib, name).argtypes = [vp]
    lib.fmi2SetupExperiment.argtypes = [vp, ctypes.c_int, dbl, dbl, ctypes.c_int, dbl]
    lib.fmi2DoStep.argtypes = [vp, dbl, dbl, ctypes.c_int]
    lib.fmi2GetReal.argtypes = [vp, u32p, ctypes.c_size_t, ctypes.POINTER(dbl)]
    lib.fmi2SetReal.argtypes = [vp, u32p, ctypes.c_size_t, ctypes.POINTER(dbl)]
    lib.fmi2GetFMUstate.argtypes = [vp, ctypes.POINTER(vp)]
    lib.fmi2DeSerializeFMUstate.argtypes = [vp, ctypes.c_char_p, ctypes.c_size_t,
                                            ctypes.POINTER(vp)]
    lib.fmi2SerializedFMUstateSize.argtypes = [vp, vp, ctypes.POINTER(ctypes.c_size_t)]
    lib.fmi2SerializeFMUstate.argtypes = [vp, vp, ctypes.c_char_p, ctypes.c_size_t]
    cb = Callbacks(_log, None, None, None, None)
    uri = Path(folder, "resources").resolve().as_uri().encode()

    def new():
        c = lib.fmi2Instantiate(b"misuse", 1, guid.encode(), uri, ctypes.byref(cb), 0, 1)
        if not c:
            raise SystemExit(f"fmi2Instantiate failed: {MESSAGES}")
        lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
        lib.fmi2EnterInitializationMode(c)
        if lib.fmi2ExitInitializationMode(c) != 0:
            raise SystemExit(f"initialisation failed: {MESSAGES}")
        return c

    out: dict = {"scenario": scenario}
    if scenario == "garbage-state":
        c = new()
        state = vp()
        lib.fmi2GetFMUstate(c, ctypes.byref(state))
        size = ctypes.c_size_t()
        lib.fmi2SerializedFMUstateSize(c, state, ctypes.byref(size))
        good = ctypes.create_string_buffer(size.value)
        lib.fmi2SerializeFMUstate(c, state, good, size)
        statuses = []
        for blob in (os.urandom(size.value), good.raw[: size.value // 3], b"\xff" * 7,
                     good.raw[:-1] + b"\x00"):
            target = vp()
            statuses.append(lib.fmi2DeSerializeFMUstate(c, blob, len(blob),
                                                        ctypes.byref(target)))
        out["statuses"] = statuses
        lib.fmi2FreeInstance(c)
    elif scenario == "unknown-vr":
        c = new()
        vr = (ctypes.c_uint32 * 2)(0, 4_000_000)
        val = (dbl * 2)()
        out["statuses"] = [lib.fmi2GetReal(c, vr, 2, val), lib.fmi2SetReal(c, vr, 2, val)]
        lib.fmi2FreeInstance(c)
        lib.fmi2FreeInstance(None)  # freeing nothing is safe too
    elif scenario == "unfreed-states":
        c = new()
        for _ in range(count):
            state = vp()
            lib.fmi2GetFMUstate(c, ctypes.byref(state))
        lib.fmi2FreeInstance(c)
        out["states"] = count
    elif scenario == "cycles":
        vr = (ctypes.c_uint32 * 2)(0, 1)
        val = (dbl * 2)(1e-3, 2e-3)
        for phase in ("warm-up", "measured"):
            if phase == "measured":
                before = rss_kib()
            for _ in range(count if phase == "measured" else 100):
                c = new()
                for j in range(3):
                    lib.fmi2SetReal(c, vr, 2, val)
                    lib.fmi2DoStep(c, j * 1e-3, 1e-3, 1)
                lib.fmi2Terminate(c)
                lib.fmi2FreeInstance(c)
        out.update(cycles=count, rss_before_kib=before, rss_after_kib=rss_kib())
    else:
        raise SystemExit(f"unknown scenario {scenario!r}")
    out["messages"] = MESSAGES[-5:]
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
