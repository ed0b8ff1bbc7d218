# One time-indexed gain matrix: N matrices of rows x cols, row-major, knot-major.
string name                            # K_lambda, K_h, K_q, ...
string description                     # what the rows and columns are (units, frames)
uint32 rows
uint32 cols
float64[] data                         # (N, rows, cols)
