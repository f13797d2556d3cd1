"""fmav-mujoco: a MuJoCo simulator for insect-inspired flapping-wing micro air vehicles."""
