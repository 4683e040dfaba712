"""A bound on the middleware teardown of a process whose work is done.

Destroying rclpy entities hangs now and then with these wheels (in the C part of destroying an
event handler, a publisher or the node, holding the GIL); :func:`exit_if_teardown_hangs` ends
the process with the code it would have had. Nothing here imports ROS.
"""
from __future__ import annotations

import sys

TEARDOWN_LIMIT = 2.0
"""Seconds the middleware teardown may take once the node's own work (bag closed) is done [s]."""


def exit_if_teardown_hangs(code: int) -> None:
    """End the process with ``code`` if what follows (teardown, interpreter exit) takes longer than the limit.

    A hang is seen in about one of several hundred node exits. It holds the GIL, so no Python
    thread can run during it: after :data:`TEARDOWN_LIMIT` ``faulthandler`` writes every
    thread's stack to stderr (the node's log), and half a second later a kernel timer calls
    ``_exit(code)`` from a thread of its own. Call it once the process's work is finished (the
    bag closed, the exit code known).
    """
    import faulthandler

    sys.stdout.flush()
    sys.stderr.flush()
    faulthandler.dump_traceback_later(TEARDOWN_LIMIT, exit=False)
    if not exit_after(TEARDOWN_LIMIT + 0.5, code):
        faulthandler.dump_traceback_later(TEARDOWN_LIMIT, exit=True)


def exit_after(seconds: float, code: int) -> bool:
    """Arm a POSIX timer whose expiry runs ``_exit(code)`` in a new thread; False where that is unavailable.

    ``timer_create`` with ``SIGEV_THREAD`` calls its function with the timer's ``sigval``, here
    the exit code, without the GIL or the interpreter (Linux, glibc).
    """
    import ctypes
    import platform

    if sys.platform != 'linux' or platform.libc_ver()[0] != 'glibc':
        return False

    class SigEvent(ctypes.Structure):
        _fields_ = [('value', ctypes.c_void_p), ('signo', ctypes.c_int), ('notify', ctypes.c_int),
                    ('function', ctypes.c_void_p), ('attributes', ctypes.c_void_p),
                    ('padding', ctypes.c_byte * 32)]

    class TimeSpec(ctypes.Structure):
        _fields_ = [('sec', ctypes.c_long), ('nsec', ctypes.c_long)]

    class ITimerSpec(ctypes.Structure):
        _fields_ = [('interval', TimeSpec), ('value', TimeSpec)]

    sigev_thread, clock_monotonic = 2, 1
    try:
        libc = ctypes.CDLL(None)
        event = SigEvent(value=code, notify=sigev_thread,
                         function=ctypes.cast(libc._exit, ctypes.c_void_p).value)
        timer = ctypes.c_void_p()
        if libc.timer_create(clock_monotonic, ctypes.byref(event), ctypes.byref(timer)) != 0:
            return False
        whole = int(seconds)
        expiry = ITimerSpec(TimeSpec(0, 0), TimeSpec(whole, int((seconds - whole) * 1e9)))
        return libc.timer_settime(timer, 0, ctypes.byref(expiry), None) == 0
    except (OSError, AttributeError):
        return False
