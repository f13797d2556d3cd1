"""dm-control task suites for the FMAV (hover and manoeuvre). The suite itself is built in its own issue."""
