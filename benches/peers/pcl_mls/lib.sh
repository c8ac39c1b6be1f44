# Helpers shared by run.sh, ab.sh and equal_accuracy.sh; sourced, not run.

# The points/s figure of a pss-mls `mls_project` or `pcl_mls` report line.
rate() { sed -n 's/.*= \([0-9]*\) points\/s.*/\1/p'; }
# The median of numbers, one a line.
median() { sort -n | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
