"""Scene files shipped with shellbody (installed as package data)."""
