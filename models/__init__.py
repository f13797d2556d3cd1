"""MJCF vehicle models shipped with fmav-mujoco (Menagerie style): fmav (scene.xml + fmav.xml), robofly."""
