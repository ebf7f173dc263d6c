"""Drivers: plain functions that turn the numerics into runs and return data (a
post-buckling continuation, the radial-path Hessian check).  The commands
(organoid.commands) call them; nothing here parses arguments or imports the commands."""
