"""Times scikit-learn's fit of the controller's GP on a training CSV (c0..c3, dx, dy): the same
kernel, bounds, normalisation and optimiser start as `cpt-arena train`, no restarts. Prints one
JSON line: {"sklearn", "n", "fit_s", "lml", "theta"}. Used by `cargo bench --bench gp`."""
import json
import sys
import time

import numpy as np
import sklearn
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

data = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1)
x, y = data[:, :4], data[:, 4:6]
kernel = ConstantKernel(1.0, (1e-5, 1e5)) * RBF(1.0, (1e-5, 1e5)) + WhiteKernel(1.0, (1e-5, 1e5))
gpr = GaussianProcessRegressor(kernel=kernel, alpha=1e-10, normalize_y=True)
t0 = time.perf_counter()
gpr.fit(x, y)
fit_s = time.perf_counter() - t0
print(json.dumps({"sklearn": sklearn.__version__, "n": len(x), "fit_s": fit_s,
                  "lml": float(gpr.log_marginal_likelihood_value_),
                  "theta": [float(v) for v in gpr.kernel_.theta]}))
