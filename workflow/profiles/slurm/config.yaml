# snakemake --profile workflow/profiles/slurm [target ...]
# Snakemake's own SLURM executor (7.19+): every job is an sbatch job with the rule's
# resources: mem_mb -> --mem, runtime (minutes) -> -t, threads -> --cpus-per-task, and for
# MPI rules (config ranks > 1) tasks -> --ntasks with the ranks started by srun.
slurm: true
jobs: 100                 # jobs queued at once
keep-going: true
rerun-incomplete: true
printshellcmds: true
latency-wait: 60          # shared file systems show outputs late
max-status-checks-per-second: 0.1
rerun-triggers: [mtime, params, input]
default-resources:
  - mem_mb=2000
  - runtime=60
  # - slurm_partition=compute     # else the cluster's default partition (sinfo)
  # - slurm_account=myproject     # else the first account sacct lists for $USER
config:
  - mpirun=srun
  - ranks=4
