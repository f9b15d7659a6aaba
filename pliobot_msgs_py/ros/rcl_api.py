"""The few rcl, rcutils and rmw C functions the project calls through ctypes, and their structs.

    rcl().take(subscription_pointer, byref(message), byref(info), None)   # senders' hot path
    publisher_gid(rclpy_publisher)                                        # 16 bytes, from rmw

rclpy 7.1 (ROS 2 Jazzy) exposes neither a message's publisher nor a publisher's own GID, so
pliobot_msgs_py.ros.senders takes messages through `rcl_take_serialized_message` and
pliobot_msgs_py.ros.membership reads GIDs through `rmw_get_gid_for_publisher`, both in the
libraries rclpy has already loaded (`loaded_library`). The structs mirror Jazzy's headers.
"""

from __future__ import annotations

import ctypes

RCL_RET_OK = 0
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401
GID_SIZE = 16  # RMW_GID_STORAGE_SIZE in ROS 2 Jazzy
RMW_LIBRARY = "librmw_fastrtps_cpp.so"
"""The rmw implementation rcl runs here (the project's only one, rmw_fastrtps_cpp)."""


class Allocator(ctypes.Structure):
    _fields_ = [
        ("allocate", ctypes.c_void_p),
        ("deallocate", ctypes.c_void_p),
        ("reallocate", ctypes.c_void_p),
        ("zero_allocate", ctypes.c_void_p),
        ("state", ctypes.c_void_p),
    ]


class SerializedMessage(ctypes.Structure):  # rcutils_uint8_array_t
    _fields_ = [
        ("buffer", ctypes.POINTER(ctypes.c_uint8)),
        ("buffer_length", ctypes.c_size_t),
        ("buffer_capacity", ctypes.c_size_t),
        ("allocator", Allocator),
    ]


class Gid(ctypes.Structure):  # rmw_gid_t
    _fields_ = [("implementation_identifier", ctypes.c_char_p), ("data", ctypes.c_uint8 * GID_SIZE)]


class MessageInfo(ctypes.Structure):  # rmw_message_info_t
    _fields_ = [
        ("source_timestamp", ctypes.c_int64),
        ("received_timestamp", ctypes.c_int64),
        ("publication_sequence_number", ctypes.c_uint64),
        ("reception_sequence_number", ctypes.c_uint64),
        ("publisher_gid", Gid),
        ("from_intra_process", ctypes.c_bool),
    ]


def loaded_library(name: str) -> ctypes.CDLL:
    """The copy of `name` this process already runs (rclpy's), found in /proc/self/maps."""
    try:
        with open("/proc/self/maps") as maps:
            for line in maps:
                path = line.rsplit(None, 1)[-1]
                if path.endswith("/" + name):
                    return ctypes.CDLL(path)
    except OSError:
        pass
    return ctypes.CDLL(name)


class Rcl:
    """The few rcl and rcutils functions the identified subscriptions call, bound once."""

    def __init__(self):
        from rclpy.impl.implementation_singleton import rclpy_implementation  # noqa: F401 (librcl)

        rcl, rcutils = loaded_library("librcl.so"), loaded_library("librcutils.so")
        self.take = rcl.rcl_take_serialized_message
        self.take.argtypes = [
            ctypes.c_void_p,
            ctypes.POINTER(SerializedMessage),
            ctypes.POINTER(MessageInfo),
            ctypes.c_void_p,
        ]
        self.take.restype = ctypes.c_int
        rcutils.rcutils_get_default_allocator.restype = Allocator
        self.default_allocator = rcutils.rcutils_get_default_allocator
        self.array_init = rcutils.rcutils_uint8_array_init
        self.array_init.argtypes = [
            ctypes.POINTER(SerializedMessage),
            ctypes.c_size_t,
            ctypes.POINTER(Allocator),
        ]
        self.array_init.restype = ctypes.c_int
        self.array_fini = rcutils.rcutils_uint8_array_fini
        self.array_fini.argtypes = [ctypes.POINTER(SerializedMessage)]
        self.array_fini.restype = ctypes.c_int


_RCL: Rcl | None = None


def rcl() -> Rcl:
    """The bound functions (bound at the first call)."""
    global _RCL
    if _RCL is None:
        _RCL = Rcl()
    return _RCL


def publisher_gid(publisher) -> bytes:
    """The 16-byte GID of rclpy `publisher`, from rmw (exact; never looked up by name)."""
    rcl = loaded_library("librcl.so")
    rmw = loaded_library(RMW_LIBRARY)
    rcl.rcl_publisher_get_rmw_handle.argtypes = [ctypes.c_void_p]
    rcl.rcl_publisher_get_rmw_handle.restype = ctypes.c_void_p
    rmw.rmw_get_gid_for_publisher.argtypes = [ctypes.c_void_p, ctypes.POINTER(Gid)]
    rmw.rmw_get_gid_for_publisher.restype = ctypes.c_int
    handle = rcl.rcl_publisher_get_rmw_handle(publisher.handle.pointer)
    gid = Gid()
    if not handle or rmw.rmw_get_gid_for_publisher(handle, ctypes.byref(gid)):
        raise RuntimeError(f"no GID for the publisher of {publisher.topic_name}")
    return bytes(gid.data)[:GID_SIZE]
