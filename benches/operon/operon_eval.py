#!/usr/bin/env python3
"""Times Operon's own tree evaluator on the shapes of `benches/benches/gp_core_operon.rs`.

Operon is not part of this project: install its Python wheel separately
(`pip install pyoperon numpy`) and run `python3 benches/operon/operon_eval.py`. The script
builds 5000 trees with Operon's balanced tree creator (target lengths uniform in 1-50, the
primitive set `+ - * aq` or `+ - *` with constants and variables, all at frequency 1),
draws their coefficients from N(0, 1) with Operon's normal coefficient initialiser, makes
10,000 rows x 10 columns uniform in [-1, 1), and times `EvaluateTrees` on one thread in
process CPU time (Operon evaluates in f32). It prints node-evaluations per second
(nodes x rows, terminals included) for each set: the best and the median of `--repeats`
passes.
"""

import argparse
import statistics
import time

import numpy as np
import pyoperon as op

ROWS, COLS, TREES, MAX_LEN = 10_000, 10, 5000, 50


def trees_for(functions, rng, ds):
    problem = op.Problem(ds)
    config = int(op.NodeType.Constant) | int(op.NodeType.Variable)
    for f in functions:
        config |= int(f)
    problem.ConfigurePrimitiveSet(config)  # every symbol at frequency 1
    pset = problem.PrimitiveSet
    creator = op.BalancedTreeCreator(pset, ds.VariableHashes, 0.0)
    coefficients = op.NormalCoefficientInitializer()
    coefficients.ParameterizeDistribution(0.0, 1.0)
    lengths = np.random.default_rng(28).integers(1, MAX_LEN, endpoint=True, size=TREES)
    trees = []
    for target in lengths:
        tree = creator(rng, int(target), 0, 1000)
        coefficients(rng, tree)
        trees.append(tree)
    return trees


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    args = parser.parse_args()
    data = np.random.default_rng(1234).uniform(-1.0, 1.0, size=(ROWS, COLS)).astype(np.float32)
    ds = op.Dataset(np.asfortranarray(data))
    rng = op.RandomGenerator(28)
    rows = op.Range(0, ROWS)
    sets = {
        "add_sub_mul_aq": [op.NodeType.Add, op.NodeType.Sub, op.NodeType.Mul, op.NodeType.Aq],
        "add_sub_mul": [op.NodeType.Add, op.NodeType.Sub, op.NodeType.Mul],
    }
    for name, functions in sets.items():
        trees = trees_for(functions, rng, ds)
        nodes = sum(t.Length for t in trees)
        kinds = {}
        for t in trees:
            for n in t.Nodes:
                kinds[n.Name] = kinds.get(n.Name, 0) + 1
        result = np.zeros(ROWS * TREES, dtype=np.float32)
        op.EvaluateTrees(trees, ds, rows, result, 1)  # warm up
        rates = []
        for _ in range(args.repeats):
            start = time.process_time()
            op.EvaluateTrees(trees, ds, rows, result, 1)
            rates.append(nodes * ROWS / (time.process_time() - start))
        print(
            f"operon/{name}: {nodes} nodes ({nodes / TREES:.1f} per tree; {kinds}); "
            f"best {max(rates):.3e}, median {statistics.median(rates):.3e} node-evaluations/s"
        )


if __name__ == "__main__":
    main()
