# Renders the data of localsigma-lobe-plot (examples/plots/lobe_plot.cpp):
#   gnuplot -e "prefix='NAME'; out='NAME.png'" docs/lobe_plot.gp
# Top: f (luminance, bsdf measure) with the local Gaussians at t1, t2 and the global one.
# Bottom: local σ against t in both measures (difference slice).
# Optional: decades=N (the f axis spans N decades below its maximum; default 5) and sigmalo=X
# (lower end of the σ axis; default automatic), e.g. -e "prefix='X'; out='X.png'; decades=6".
if (!exists("decades")) decades = 5
load prefix.'_params.gp'
set terminal pngcairo size 1000,900 enhanced font 'DejaVu Sans,12'
set output out
set multiplot layout 2,1 title title.sprintf(", {/Symbol q}_d = %g°", thetad)
set xrange [0:tmax]
set xlabel "t = tan {/Symbol q}_h"
set ylabel "f (luminance, sr^{-1})"
set logscale y
set format y "10^{%L}"
set key top right box opaque
set grid xtics ytics lc rgb '#dddddd'
set arrow 1 from t1, graph 0 to t1, graph 1 nohead dt 3 lc rgb '#1f77b4'
set arrow 2 from t2, graph 0 to t2, graph 1 nohead dt 3 lc rgb '#2ca02c'
stats prefix.'_curves.dat' u 2 nooutput
set yrange [STATS_max*10**(-decades):STATS_max*3]
plot prefix.'_curves.dat' u 1:2 w l lw 3 lc rgb 'black' t 'f', \
     '' u 1:3 w l lw 2 lc rgb '#1f77b4' t sprintf('local Gaussian at t_1 = %.2f: {/Symbol s} = %.3f', t1, s1), \
     '' u 1:4 w l lw 2 lc rgb '#2ca02c' t sprintf('local Gaussian at t_2 = %.2f: {/Symbol s} = %.3f', t2, s2), \
     '' u 1:5 w l lw 2 dt 4 lc rgb '#ff7f0e' t sprintf('single global Gaussian: {/Symbol s} = %.3f', sg), \
     '+' u (t1):(f1) every ::0::0 w p pt 5 ps 1.4 lc rgb '#1f77b4' notitle, \
     '+' u (t2):(f2) every ::0::0 w p pt 5 ps 1.4 lc rgb '#2ca02c' notitle
unset arrow
unset logscale y
set format y "%g"
set autoscale y
set logscale y
set ylabel "local {/Symbol s}"
set yrange [*:*]
if (exists("sigmalo")) set yrange [sigmalo:*]
set key bottom right box opaque
plot prefix.'_curves.dat' u 1:6 w l lw 2 lc rgb '#9467bd' t 'local {/Symbol s}, slope measure (f cos^4{/Symbol q}_h)', \
     '' u 1:7 w l lw 2 dt 2 lc rgb '#8c564b' t 'local {/Symbol s}, bsdf measure (f)'
unset multiplot
