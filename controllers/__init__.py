"""Controller plugins, registered through the ``cablesim.controllers`` entry-point group."""
