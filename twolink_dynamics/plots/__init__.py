"""Figures and the report of runs' bags (matplotlib, Agg backend, no ROS import)."""
