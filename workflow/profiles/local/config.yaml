# snakemake --profile workflow/profiles/local [-j N] [target ...]   (make figures)
cores: 2
keep-going: true          # one failed case does not stop the others
rerun-incomplete: true    # a job killed half-way is redone, never taken as done
printshellcmds: true
# the cases run for minutes to hours: rerun on changed outputs/inputs/params, not on edits of
# a rule's shell line that do not change what it computes
rerun-triggers: [mtime, params, input]
