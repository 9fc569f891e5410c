"""The numerical core: pure numpy / scipy / pinocchio / coal / trimesh / clarabel, no web imports."""
