"""The application layer: the ``vo-gym`` command line and the reproduction of the paper."""
