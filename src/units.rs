//! The problem's constants in one home: units, sampling, the neighbour grid, the maneuver
//! classes and the NGSIM CSV header. NGSIM speaks feet and 10 Hz frames, the models 5 Hz
//! steps, the JS API and reports metres.

/// Metres per foot (NGSIM positions are feet; the JS API and reports speak metres).
pub const M_PER_FT: f32 = M_PER_FT_F64 as f32;
/// The same, exact in f64 (SUMO's metres).
pub const M_PER_FT_F64: f64 = 0.3048;
/// NGSIM lanes are about 12 ft wide (where a position must be turned into a lane).
pub const LANE_WIDTH_FT: f32 = 12.0;

/// NGSIM's frame period (10 Hz), seconds.
pub const FRAME_S: f32 = 0.1;
/// 10 Hz frames per 5 Hz step of the models.
pub const STEP: usize = 2;
/// Seconds per 5 Hz step.
pub const DT_S: f32 = FRAME_S * STEP as f32;
/// 5 Hz steps in one second: CV's velocity window (the last second of history).
pub const STEPS_PER_S: usize = 5;

/// History points at 5 Hz: t-30, t-28, ..., t frames (3 s).
pub const HIST_LEN: usize = 16;
/// Future points at 5 Hz: t+2, ..., t+50 frames (5 s).
pub const FUT_LEN: usize = 25;
/// Frames of history a sample needs before its current frame.
pub const HIST_FRAMES: usize = (HIST_LEN - 1) * STEP;

/// Neighbour grid: 3 lanes (left, own, right) x 13 cells of 15 ft, centred at -90..+90 ft.
pub const GRID_LANES: usize = 3;
/// Rows of the neighbour grid (cells along the road).
pub const GRID_ROWS: usize = 13;
/// Cells of the neighbour grid.
pub const GRID_CELLS: usize = GRID_LANES * GRID_ROWS;
/// Length of a grid cell along the road, feet.
pub const CELL_FT: f32 = 15.0;
/// Neighbours are kept where |dy| < this (longitudinal half-length of the grid).
pub const GRID_REACH_FT: f32 = 90.0;
/// Half the lateral extent of the grid: its own lane and one lane either side.
pub const GRID_HALF_WIDTH_FT: f32 = 1.5 * LANE_WIDTH_FT;

/// Lateral maneuvers (keep lane, left, right) and longitudinal ones (normal, braking).
pub const LAT_MODES: usize = 3;
/// Longitudinal maneuver classes (normal, braking).
pub const LON_MODES: usize = 2;
/// Maneuver modes the multimodal policies decode: index lon * LAT_MODES + lat.
pub const MODES: usize = LAT_MODES * LON_MODES;
/// Width of a maneuver encoding: one-hot lateral | one-hot longitudinal.
pub const MANEUVER_WIDTH: usize = LAT_MODES + LON_MODES;

/// The header of NGSIM's CSV export (25 columns), as the synthetic and SUMO writers emit it.
pub const CSV_HEADER: &str = "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,v_length,v_Width,v_Class,v_Vel,v_Acc,Lane_ID,O_Zone,D_Zone,Int_ID,Section_ID,Direction,Movement,Preceding,Following,Space_Headway,Time_Headway,Location";
