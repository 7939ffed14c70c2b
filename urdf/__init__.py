"""Hand models shipped with pingrasp (URDF package data, see ``pingrasp.hand.shipped_urdf``)."""
