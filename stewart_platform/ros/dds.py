# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The Fast DDS profile of the project's processes (``config/fastdds_profile.xml``).

Shared-memory segments of 8 MB and port queues of 16384 messages instead of 512 KB and 512, and
UDP on 127.0.0.1 only (used only with the LOCALHOST discovery range). Measured: a reader stalled
for 0.3 s at 2 kHz (SIGSTOP) loses about 360 of 630 samples per topic with the defaults (the
queues of a node that is not scheduled overflow; KEEP_LAST 10 writers cannot repair that), none
with this profile on both ends. A loaded 2-core machine stalls processes that long.

ROS-free: it only sets environment variables, read by a process when it creates its first
participant.
"""

from stewart_platform.errors import PresetError
from stewart_platform.preset import config_dir

#: File name of the profile in the config directory.
PROFILE_FILE = 'fastdds_profile.xml'


def profile_path():
    """Path of the shipped profile, or ``None`` when the config directory has none."""
    try:
        path = config_dir() / PROFILE_FILE
    except PresetError:
        return None
    return path if path.is_file() else None


def use_fastdds_profile(env):
    """Point ``env`` (a dict, or ``os.environ`` before the process's first participant) at the
    project's profile, with the LOCALHOST discovery range, Fast DDS, and no profile of the
    user's; returns the profile's path, or ``None`` when ``env`` is left alone.
    """
    if env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') != 'LOCALHOST' or \
            env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') != 'rmw_fastrtps_cpp' or \
            env.get('FASTRTPS_DEFAULT_PROFILES_FILE') or env.get('FASTDDS_DEFAULT_PROFILES_FILE'):
        return None
    path = profile_path()
    if path is None:
        return None
    env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(path)
    return str(path)
