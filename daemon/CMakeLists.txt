# calib_core: solver, session, control (varlink), store (SQLite), flash commit. calibd: the daemon.
add_subdirectory(solver)
