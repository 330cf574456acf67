# Renders the data of localsigma-layered-oracle (examples/plots/layered_oracle.cpp), run in the
# directory that holds layered_albedo.dat and layered_sigma.dat:
#   gnuplot -e "which='albedo'; out='layered_albedo.png'" docs/layered_coat.gp
#   gnuplot -e "which='sigma'; out='layered_sigma.png'" docs/layered_coat.gp
set terminal pngcairo size 1000,820 enhanced font 'DejaVu Sans,12'
set output out
set grid xtics ytics lc rgb '#dddddd'
set key box opaque
if (which eq 'albedo') {
    set multiplot layout 2,1 title "Directional albedo (luminance) of a coat (η 1.5) — ours, random walk, single scattering"
    set xrange [0:82]
    set xlabel "{/Symbol q}_i (degrees)"
    set ylabel "albedo"
    set key bottom left
    set title "coat α 0.1 over Lambert (0.8, 0.3, 0.2)"
    plot 'layered_albedo.dat' u 1:2 w l lw 3 lc rgb 'black' t 'ours (internal reflections)', \
         '' u 1:3:4 w yerrorbars pt 7 ps 0.8 lc rgb '#d62728' t 'random walk, same interface (2·10^5 paths)', \
         '' u 1:5 w lp dt 2 pt 6 lc rgb '#2ca02c' t 'random walk, microfacet transmission', \
         '' u 1:6 w l lw 2 dt 4 lc rgb '#1f77b4' t 'single scattering (internal\_reflections: false)'
    set title "coat α 0.05 over rough copper (Beckmann α 0.3)"
    plot 'layered_albedo.dat' u 1:7 w l lw 3 lc rgb 'black' t 'ours (internal reflections)', \
         '' u 1:8:9 w yerrorbars pt 7 ps 0.8 lc rgb '#d62728' t 'random walk, same interface (2·10^5 paths)', \
         '' u 1:10 w lp dt 2 pt 6 lc rgb '#2ca02c' t 'random walk, microfacet transmission', \
         '' u 1:11 w l lw 2 dt 4 lc rgb '#1f77b4' t 'single scattering (internal\_reflections: false)'
    unset multiplot
} else {
    set multiplot layout 2,1 title "Coated plastic (coat α 0.05, η 1.5 over Lambert (0.8, 0.3, 0.2)), {/Symbol q}_d = 20°, difference slice"
    set xrange [0:1.2]
    set xlabel "t = tan {/Symbol q}_h"
    set ylabel "f (luminance, sr^{-1})"
    set logscale y
    set format y "10^{%L}"
    set key top right
    plot 'layered_sigma.dat' u 1:4 w l lw 3 lc rgb 'black' t 'f, internal reflections', \
         '' u 1:5 w l lw 2 dt 4 lc rgb '#1f77b4' t 'f, single scattering'
    set ylabel "local {/Symbol s} (slope measure)"
    set format y "%g"
    set yrange [0.01:20]
    set key bottom right
    plot 'layered_sigma.dat' u 1:($6 == 0 ? $2 : 1/0) w l lw 3 lc rgb 'black' t '{/Symbol s}, internal reflections', \
         '' u 1:($7 == 0 ? $3 : 1/0) w l lw 2 dt 4 lc rgb '#1f77b4' t '{/Symbol s}, single scattering'
    unset multiplot
}
