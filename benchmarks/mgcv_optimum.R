# The optimum of mgcv's fit of the same rows, for benchmarks/bench_analyze.py.
# Usage: Rscript mgcv_optimum.R ROWS.csv OUT.json [k]
# ROWS.csv: columns N, altitude, distance, catch (0/1). Fits
#   bam(catch ~ te(log N, altitude, distance, k = k), binomial, method = "fREML",
#       discrete = TRUE)  (mgcv's big-data path: covariates discretised, as stoop bins)
# (the paper's model with N on the log scale stoop uses by default), then takes the argmax
# of the fitted P over a 61^3 grid of the box the rows cover, as stoop's grid argmax does.
suppressMessages(library(mgcv))
args <- commandArgs(trailingOnly = TRUE)
k <- if (length(args) >= 3) as.integer(args[3]) else 8L
d <- read.csv(args[1])
d$lN <- log(d$N)
t0 <- proc.time()[["elapsed"]]
fit <- bam(catch ~ te(lN, altitude, distance, k = k), family = binomial, data = d,
           method = "fREML", discrete = TRUE, nthreads = 1)
t_fit <- proc.time()[["elapsed"]] - t0
g <- expand.grid(distance = seq(min(d$distance), max(d$distance), length.out = 61),
                 altitude = seq(min(d$altitude), max(d$altitude), length.out = 61),
                 lN = seq(min(d$lN), max(d$lN), length.out = 61))
p <- predict(fit, g, type = "response", block.size = 50000)
i <- which.max(p)
sp <- paste(format(fit$sp, digits = 6), collapse = ", ")
cat(sprintf('{"N": %.6g, "altitude": %.6g, "distance": %.6g, "p": %.6g, "fit_s": %.3f, "edf": %.4g, "sp": [%s], "k": %d, "mgcv": "%s"}\n',
            exp(g$lN[i]), g$altitude[i], g$distance[i], p[i], t_fit, sum(fit$edf), sp, k,
            as.character(packageVersion("mgcv"))), file = args[2])
