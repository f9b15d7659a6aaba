"""The project's configuration error, raised in one line that names what is wrong.

    raise ParameterError("parameter 'piezo.length_m' = -1 must be positive")

Parameter files, scenarios and node parameters (pliobot_msgs_py.params, yaml_files) raise it; a
command prints its text as its one line and exits with its bad-input status.
"""

from __future__ import annotations


class ParameterError(ValueError):
    """A parameter is unknown, missing, of the wrong type or out of its allowed range, or the file
    that holds it cannot be read as the project's YAML."""
