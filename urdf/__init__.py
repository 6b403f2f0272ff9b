"""The URDF files of mm_fac, installed as package data (see README.md here)."""
