# One phase of the speed profile v_L(gamma) (paper Sec. VII, eq. 57).
# On [gamma_start, gamma_end] the speed goes from v_start to v_end along the quintic
# Bernstein blend; v_start == v_end is a cruise phase. After the last phase the speed
# stays at the last v_end (the stop phase when that is 0).
float64 gamma_start                        # [m]
float64 gamma_end                          # [m]
float64 v_start                            # [m/s]
float64 v_end                              # [m/s]
