# Feedback gains for one motion plan (thesis Ch. 5, Fig. 31 and 32).
string plan_id                         # MotionPlan.plan_id these gains belong to
float64[] times_sec                    # (N) knot times [s]
GainMatrix[] gains
