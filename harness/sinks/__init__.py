"""Sinks of the run record: the Parquet record itself, MAVLink 2 streams and tlogs, rerun recordings."""
