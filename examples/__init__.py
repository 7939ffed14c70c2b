"""Example grasps and scripts shipped with pingrasp (``pingrasp.examples``)."""
