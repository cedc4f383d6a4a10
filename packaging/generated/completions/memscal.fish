# Print an optspec for argparse to handle cmd's options that are independent of any subcommand.
function __fish_memscal_global_optspecs
    string join \n h/help V/version
end

function __fish_memscal_needs_command
    # Figure out if the current invocation already has a command.
    set -l cmd (commandline -opc)
    set -e cmd[1]
    argparse -s (__fish_memscal_global_optspecs) -- $cmd 2>/dev/null
    or return
    if set -q argv[1]
        # Also print the command, so this can be used to figure out what it is.
        echo $argv[1]
        return 1
    end
    return 0
end

function __fish_memscal_using_subcommand
    set -l cmd (__fish_memscal_needs_command)
    test -z "$cmd"
    and return 1
    contains -- $cmd[1] $argv
end

complete -c memscal -n "__fish_memscal_needs_command" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_needs_command" -s V -l version -d 'Print version'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "gui" -d 'Open the wizard (the default with no subcommand)'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "simulate" -d 'Record a whole plan from the simulated IMU (a random unit, deterministic for a seed)'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "calibrate" -d 'Calibrate a unit over a serial port: wait for every planned pose and rate step, fit, write'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "fit" -d 'Fit a recording and write a calibration file'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "export" -d 'Write a memscal calibration file in another format (C header, imucal JSON) or again'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "apply" -d 'Apply a calibration (memscal or imucal JSON) to a recording: a corrected CSV, SI units'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "verify" -d 'Check a calibration on a fresh capture of the plan (a recording, or live with --port). Exit 0 when every check passes, 5 when one fails'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "noise" -d 'Noise figures of a long still recording: Allan deviation, white noise N, bias instability B, random walk K per axis; noise.json and Kalibr\'s imu.yaml'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "report" -d 'A unit\'s calibration certificate: one self-contained HTML page, printable on A4'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "history" -d 'A unit\'s calibrations from the history and what changed between them (or CSV)'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "device" -d 'The calibration held in the unit itself: read it, write one into it'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "ports" -d 'Every serial port (USB ids, serial number, driver, /dev/serial/by-id/ name) and what stands in the way: the group to join, a program holding it, brltty, an FTDI latency. Exit 1 when a port cannot be used as it is'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "manpage" -d 'Write the man pages into DIR (for packaging)'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "completions" -d 'Print the completion script for SHELL (bash, zsh, fish, elvish, powershell)'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "import" -d 'A flight log or a robot bag (PX4 ULog, ROS 2 MCAP or SQLite) as memscal\'s CSV, or `--list` what in it holds IMU or magnetometer data'
complete -c memscal -n "__fish_memscal_needs_command" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
complete -c memscal -n "__fish_memscal_using_subcommand gui" -l speed -d 'Run the simulated unit this many times faster than real time' -r
complete -c memscal -n "__fish_memscal_using_subcommand gui" -l plan -d 'A preset (seed, quick, poses, free) or a plan TOML file on the Plan page from the start (the autopilot runs it)' -r
complete -c memscal -n "__fish_memscal_using_subcommand gui" -l autopilot -d 'The wizard drives itself on the simulated unit (a demonstration)'
complete -c memscal -n "__fish_memscal_using_subcommand gui" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l plan -d 'A preset (seed, quick, poses, free, mag) or a plan TOML file' -r
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l rate-hz -d 'Samples per second (at most 100 kHz)' -r
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l seed -r
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l out -d 'The recording to write (CSV)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l truth -d 'Also write the true error model (JSON)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l tilt-deg -d '1σ tilt of each placement, degrees (an imperfect fixture; 0 to 45)' -r
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l unit-seed -d 'The unit\'s parameters from this seed (default --seed): the same unit, a new session' -r
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l protocol -d 'With --pty: text, mavlink or witmotion' -r
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l speed -d 'With --pty: this many times real time' -r
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l link -d 'With --pty: also make this symlink to the terminal (an existing file is never replaced; the link is removed when the simulator ends)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l duration-s -d 'With --pty: stop after this much simulated time, seconds' -r
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l start-after-s -d 'With --pty: stay silent this long after printing the path (time to connect), seconds' -r
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l table-link -d 'With --pty: a symlink to the table\'s terminal (implies --table)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l units -d 'With --pty: this many units on one fixture, each on its own terminal (paths printed in order) with the seed --seed + k - 1; POSE, MOUNT, RATE, FACE on any act on all. With several, --link P makes P1, P2, … and --truth T.json writes T1.json, T2.json, …' -r
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l fault -d 'With --pty: unit UNIT fails at AT_S simulated seconds: UNIT:KIND:AT_S, KIND unplug (its terminal and link vanish), silent or garbage (e.g. 5:unplug:20). Repeatable, one per unit' -r
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l shuffle -d 'Take the poses in a random order'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l noise-free -d 'No noise and no quantisation'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l temperature -d 'Add a temperature column'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l earth-rate -d 'Add the Earth\'s rate (uses the plan\'s latitude, else 45°)'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l thermal -d 'A temperature-chamber session: the plan at each plateau of its [thermal] section (else -10, 10, 25, 40, 60 °C), ramps between, a unit drifting with temperature'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l mag -d 'Add a magnetometer (mx,my,mz in µT): hard iron up to 30 µT, soft iron up to 8 %/4 %, the chip turned 2° against the accelerometer, 0.15 µT of noise, 48 µT at 62° of dip (`--plan free`; `--plan mag` always has it, alone)'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l magnet -d 'With a magnetometer: a magnet passes the unit once during the session'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l pty -d 'Stream live on a new pseudo-terminal instead (prints its path; commands POSE, MOUNT, RATE, FACE, FLIP, SCRIPT, QUIT on the same line)'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l auto -d 'With --pty: run the plan by itself from the start'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l table -d 'With --pty: also a simulated rate table on a second pseudo-terminal (its path on the second line), speaking Ideal Aerosmith\'s ASCII set and turning the unit'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l repeat -d 'With --pty --auto: start the plan\'s script again each time it ends (a soak or a bench)'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l gyro-dynamics -d 'With --pty: the gyro has a delay and a low-pass per axis (seen by an oscillation; in --truth as gyroscope_dynamics)'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -l table-column -d 'With --pty, text: a last column `table`, the table\'s rate at each sample\'s time (a bench\'s acquisition sampling the table with the unit); --columns …,table reads it'
complete -c memscal -n "__fish_memscal_using_subcommand simulate" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l port -d 'The port: /dev/ttyUSB0, /dev/serial/by-id/…, a pseudo-terminal. Repeat it for a batch of units on one fixture (each read on its own, written as <serial>.json in --out-dir)' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l baud -d 'Baud rate of the serial port (a pseudo-terminal ignores it). With several --port: once for all, or once per port in the order of the ports' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l protocol -d 'text, mavlink or witmotion. With several --port: once for all, or once per port in order' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l columns -d 'Text: the column map, e.g. gx,gy,gz,ax,ay,az,t (`_` skips a column). With several --port: once for all, or once per port in order' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l imu -d 'MAVLink: which IMU (0, 1, 2). With several --port: once for all, or once per port in order' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l record -d 'Keep everything received in this recording (a new CSV, synced every second; an existing file is never replaced). With several --port: --record-dir instead' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l timeout-s -d 'Give up when the plan is not complete after this long, seconds' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l reconnect-s -d 'How long a lost port may stay away, seconds (with several --port, also how long a unit may be silent or stream nothing readable before it is given up)' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l accel-unit -d 'Accelerometer: mps2, g, mg or `counts:<counts per g>` [default: mps2; MAVLink RAW_IMU: mg]' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l gyro-unit -d 'Gyroscope: rads, mrads, dps, mdps or counts:<counts per deg/s> [default: rads on a port (MAVLink RAW_IMU: mrads), dps in an imucal session]' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l mag-unit -d 'Magnetometer (the text protocol\'s mx,my,mz columns): uT, mG, G or nT [default: uT]' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l plan -d 'A preset (seed, quick, poses, free) or a plan TOML file' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l out -d 'The calibration file to write (JSON); one --port only' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l out-dir -d 'A batch\'s folder: each unit\'s calibration as <serial>.json (an existing one is never replaced: the batch is refused before it starts)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l record-dir -d 'A batch\'s recordings, each unit\'s as <serial>.csv [default: --out-dir]' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l straggler-s -d 'A batch: a unit still missing part of the plan this long after the last other unit ended is given up (named at the end, exit 8), seconds' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l method -r -f -a "ls\t''
rls\t''
ft\t''"
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l serial -d 'The unit\'s serial. With several --port: once per port, in the order of the ports (a port without one: the unit\'s own from memscal firmware\'s MC INFO, else the port\'s name)' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l operator -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l site -d 'Where the unit was calibrated: the lab, the line' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l bench -d 'The bench: fixture, rate table, the equipment used' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l db -d 'The history database: a SQLite file, or postgres://user@host:port/dbname [default: $MEMSCAL_DB, else history.sqlite in the user\'s data folder]' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l table -d 'The rate table\'s serial port: memscal commands the plan\'s rate steps and oscillations and records the table\'s rate as `table_dps` (docs/table.md)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l table-protocol -d 'What the table speaks: aerosmith (Ideal Aerosmith\'s ASCII set) or gcode (Klipper, Marlin, GRBL)' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l table-baud -d 'The table port\'s baud rate' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l table-accel -d 'The acceleration of every rate change, °/s²' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l table-max-rate -d 'The table\'s fastest rate, °/s, from its specification [default: aerosmith 1000, gcode 360]' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l table-axis -d 'G-code: the rotary axis letter, or Klipper\'s manual stepper\'s name' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l table-reply-s -d 'The longest wait for the table\'s answer before it counts as silent, seconds' -r
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l allow-partial -d 'Accept an axis seen on one side only (its parameters then have no residual check)'
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l simulated -d 'The unit is memscal\'s simulator (`memscal simulate`): the certificate says so'
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -l no-history -d 'Do not record this in the calibration history'
complete -c memscal -n "__fish_memscal_using_subcommand calibrate" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l format -d 'The recording\'s format' -r -f -a "memscal\t'memscal\'s CSV: `t_s,ax,ay,az,gx,gy,gz[,temp_c]`, SI units'
imucal\t'imucal\'s session CSV: acc_x…gyr_z by name, no time column (needs --rate-hz)'
imu_tk\t'imu_tk\'s count files, one per triad: --accel FILE --gyro FILE'"
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l accel -d 'imu_tk: the accelerometer\'s count file (t x y z)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l gyro -d 'imu_tk: the gyroscope\'s count file (t x y z)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l rate-hz -d 'Sample rate in Hz: for a recording without a time column (imucal: required), or to override a time column that cannot be trusted' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l accel-unit -d 'Accelerometer: mps2, g, mg or `counts:<counts per g>` [default: mps2; MAVLink RAW_IMU: mg]' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l gyro-unit -d 'Gyroscope: rads, mrads, dps, mdps or counts:<counts per deg/s> [default: rads on a port (MAVLink RAW_IMU: mrads), dps in an imucal session]' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l mag-unit -d 'Magnetometer (the text protocol\'s mx,my,mz columns): uT, mG, G or nT [default: uT]' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l turn-deg -d 'imucal: the angle of each x_rot/y_rot/z_rot turn, degrees (imucal expects −360)' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l accel-scale -d 'imu_tk: accelerometer counts per m/s², x,y,z (fitted from the still poses when absent)' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l gyro-scale -d 'imu_tk: gyroscope counts per rad/s, x,y,z' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l topic -d 'A log\'s IMU topic: a ROS topic (/imu/data), or a PX4 topic (sensor_combined, sensor_accel; NAME:N for instance N) [default: the only one; PX4: the most samples]' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l mag-topic -d 'A log\'s magnetometer topic (sensor_msgs/msg/MagneticField; PX4: `sensor_mag[:N]`)' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l instance -d 'A PX4 topic\'s instance (multi_id) [default: the topic\'s, else 0]' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l log-format -d 'The log\'s format, when it is not to be told from its first bytes: ulog, dataflash, rosbag2, rosbag1 or mcap' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l plan -d 'A preset (seed, quick, poses, free, mag) or a plan TOML file [default: seed; imucal: poses, and with a section list the six poses and a turn about each axis]' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l segments -d '`auto` to detect the segments, `parts` for the sections a pre-cut imucal file names, or a JSON file: memscal segments or imucal\'s section list' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l method -d 'The method whose result fills the file\'s top-level blocks' -r -f -a "ls\t''
rls\t''
ft\t''"
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l gravity -d 'Local gravity in m/s² (9.7 to 9.9), overriding the plan\'s' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l out -d 'The calibration file to write (JSON)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l save-segments -d 'Also write the segments used (JSON, readable by --segments)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l noise -d 'A noise.json from `memscal noise` on a long still record of this unit: each segment mean\'s 1σ from its Allan curves (a drifting bias), and its figures copied into the file' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l field-ut -d 'The local field in µT (the World Magnetic Model\'s, 1 to 1000): the corrected magnetometer norm is then this; without it the sensor\'s own mean scale is kept and the field it reads is reported' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l serial -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l operator -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l notes -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l site -d 'Where the unit was calibrated: the lab, the line' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l bench -d 'The bench: fixture, rate table, the equipment used' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l db -d 'The history database: a SQLite file, or postgres://user@host:port/dbname [default: $MEMSCAL_DB, else history.sqlite in the user\'s data folder]' -r
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l allow-partial -d 'Accept an axis seen on one side only (its parameters then have no residual check)'
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l simulated -d 'The unit is memscal\'s simulator (`memscal simulate`): the certificate says so'
complete -c memscal -n "__fish_memscal_using_subcommand fit" -l no-history -d 'Do not record this in the calibration history'
complete -c memscal -n "__fish_memscal_using_subcommand fit" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c memscal -n "__fish_memscal_using_subcommand export" -l format -r -f -a "memscal\t'memscal JSON v1 (read strictly, written again: a check and a copy)'
c\t'A C header: static const float correction matrix and offset per triad'
imucal\t'imucal JSON, format 2.0.0, cal_type Ferraris'"
complete -c memscal -n "__fish_memscal_using_subcommand export" -l out -r -F
complete -c memscal -n "__fish_memscal_using_subcommand export" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l format -d 'The recording\'s format' -r -f -a "memscal\t'memscal\'s CSV: `t_s,ax,ay,az,gx,gy,gz[,temp_c]`, SI units'
imucal\t'imucal\'s session CSV: acc_x…gyr_z by name, no time column (needs --rate-hz)'
imu_tk\t'imu_tk\'s count files, one per triad: --accel FILE --gyro FILE'"
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l accel -d 'imu_tk: the accelerometer\'s count file (t x y z)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l gyro -d 'imu_tk: the gyroscope\'s count file (t x y z)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l rate-hz -d 'Sample rate in Hz: for a recording without a time column (imucal: required), or to override a time column that cannot be trusted' -r
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l accel-unit -d 'Accelerometer: mps2, g, mg or `counts:<counts per g>` [default: mps2; MAVLink RAW_IMU: mg]' -r
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l gyro-unit -d 'Gyroscope: rads, mrads, dps, mdps or counts:<counts per deg/s> [default: rads on a port (MAVLink RAW_IMU: mrads), dps in an imucal session]' -r
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l mag-unit -d 'Magnetometer (the text protocol\'s mx,my,mz columns): uT, mG, G or nT [default: uT]' -r
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l turn-deg -d 'imucal: the angle of each x_rot/y_rot/z_rot turn, degrees (imucal expects −360)' -r
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l accel-scale -d 'imu_tk: accelerometer counts per m/s², x,y,z (fitted from the still poses when absent)' -r
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l gyro-scale -d 'imu_tk: gyroscope counts per rad/s, x,y,z' -r
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l topic -d 'A log\'s IMU topic: a ROS topic (/imu/data), or a PX4 topic (sensor_combined, sensor_accel; NAME:N for instance N) [default: the only one; PX4: the most samples]' -r
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l mag-topic -d 'A log\'s magnetometer topic (sensor_msgs/msg/MagneticField; PX4: `sensor_mag[:N]`)' -r
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l instance -d 'A PX4 topic\'s instance (multi_id) [default: the topic\'s, else 0]' -r
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l log-format -d 'The log\'s format, when it is not to be told from its first bytes: ulog, dataflash, rosbag2, rosbag1 or mcap' -r
complete -c memscal -n "__fish_memscal_using_subcommand apply" -l out -r -F
complete -c memscal -n "__fish_memscal_using_subcommand apply" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l format -d 'The recording\'s format' -r -f -a "memscal\t'memscal\'s CSV: `t_s,ax,ay,az,gx,gy,gz[,temp_c]`, SI units'
imucal\t'imucal\'s session CSV: acc_x…gyr_z by name, no time column (needs --rate-hz)'
imu_tk\t'imu_tk\'s count files, one per triad: --accel FILE --gyro FILE'"
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l accel -d 'imu_tk: the accelerometer\'s count file (t x y z)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l gyro -d 'imu_tk: the gyroscope\'s count file (t x y z)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l rate-hz -d 'Sample rate in Hz: for a recording without a time column (imucal: required), or to override a time column that cannot be trusted' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l accel-unit -d 'Accelerometer: mps2, g, mg or `counts:<counts per g>` [default: mps2; MAVLink RAW_IMU: mg]' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l gyro-unit -d 'Gyroscope: rads, mrads, dps, mdps or counts:<counts per deg/s> [default: rads on a port (MAVLink RAW_IMU: mrads), dps in an imucal session]' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l mag-unit -d 'Magnetometer (the text protocol\'s mx,my,mz columns): uT, mG, G or nT [default: uT]' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l turn-deg -d 'imucal: the angle of each x_rot/y_rot/z_rot turn, degrees (imucal expects −360)' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l accel-scale -d 'imu_tk: accelerometer counts per m/s², x,y,z (fitted from the still poses when absent)' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l gyro-scale -d 'imu_tk: gyroscope counts per rad/s, x,y,z' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l topic -d 'A log\'s IMU topic: a ROS topic (/imu/data), or a PX4 topic (sensor_combined, sensor_accel; NAME:N for instance N) [default: the only one; PX4: the most samples]' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l mag-topic -d 'A log\'s magnetometer topic (sensor_msgs/msg/MagneticField; PX4: `sensor_mag[:N]`)' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l instance -d 'A PX4 topic\'s instance (multi_id) [default: the topic\'s, else 0]' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l log-format -d 'The log\'s format, when it is not to be told from its first bytes: ulog, dataflash, rosbag2, rosbag1 or mcap' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l port -d 'Capture live from this port instead of reading a recording' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l baud -d 'Baud rate of the serial port (a pseudo-terminal ignores it). With several --port: once for all, or once per port in the order of the ports' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l protocol -d 'text, mavlink or witmotion. With several --port: once for all, or once per port in order' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l columns -d 'Text: the column map, e.g. gx,gy,gz,ax,ay,az,t (`_` skips a column). With several --port: once for all, or once per port in order' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l imu -d 'MAVLink: which IMU (0, 1, 2). With several --port: once for all, or once per port in order' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l record -d 'Keep everything received in this recording (a new CSV, synced every second; an existing file is never replaced). With several --port: --record-dir instead' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l timeout-s -d 'Give up when the plan is not complete after this long, seconds' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l reconnect-s -d 'How long a lost port may stay away, seconds (with several --port, also how long a unit may be silent or stream nothing readable before it is given up)' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l plan -d 'A preset (seed, quick, poses) or a plan TOML file' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l segments -d 'With a recording: `auto`, `parts` or a segments JSON file' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l gravity -d 'Local gravity in m/s² (9.7 to 9.9), overriding the plan\'s' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l tolerance -d 'Tolerances (TOML); the defaults are in docs/formats.md' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l out -d 'Also write the checks here (JSON, as the wizard\'s .verify.json; `memscal report --verify`)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l db -d 'The history database: a SQLite file, or postgres://user@host:port/dbname [default: $MEMSCAL_DB, else history.sqlite in the user\'s data folder]' -r
complete -c memscal -n "__fish_memscal_using_subcommand verify" -l no-history -d 'Do not record this in the calibration history'
complete -c memscal -n "__fish_memscal_using_subcommand verify" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l format -d 'The recording\'s format' -r -f -a "memscal\t'memscal\'s CSV: `t_s,ax,ay,az,gx,gy,gz[,temp_c]`, SI units'
imucal\t'imucal\'s session CSV: acc_x…gyr_z by name, no time column (needs --rate-hz)'
imu_tk\t'imu_tk\'s count files, one per triad: --accel FILE --gyro FILE'"
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l accel -d 'imu_tk: the accelerometer\'s count file (t x y z)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l gyro -d 'imu_tk: the gyroscope\'s count file (t x y z)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l rate-hz -d 'Sample rate in Hz: for a recording without a time column (imucal: required), or to override a time column that cannot be trusted' -r
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l accel-unit -d 'Accelerometer: mps2, g, mg or `counts:<counts per g>` [default: mps2; MAVLink RAW_IMU: mg]' -r
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l gyro-unit -d 'Gyroscope: rads, mrads, dps, mdps or counts:<counts per deg/s> [default: rads on a port (MAVLink RAW_IMU: mrads), dps in an imucal session]' -r
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l mag-unit -d 'Magnetometer (the text protocol\'s mx,my,mz columns): uT, mG, G or nT [default: uT]' -r
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l turn-deg -d 'imucal: the angle of each x_rot/y_rot/z_rot turn, degrees (imucal expects −360)' -r
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l accel-scale -d 'imu_tk: accelerometer counts per m/s², x,y,z (fitted from the still poses when absent)' -r
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l gyro-scale -d 'imu_tk: gyroscope counts per rad/s, x,y,z' -r
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l topic -d 'A log\'s IMU topic: a ROS topic (/imu/data), or a PX4 topic (sensor_combined, sensor_accel; NAME:N for instance N) [default: the only one; PX4: the most samples]' -r
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l mag-topic -d 'A log\'s magnetometer topic (sensor_msgs/msg/MagneticField; PX4: `sensor_mag[:N]`)' -r
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l instance -d 'A PX4 topic\'s instance (multi_id) [default: the topic\'s, else 0]' -r
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l log-format -d 'The log\'s format, when it is not to be told from its first bytes: ulog, dataflash, rosbag2, rosbag1 or mcap' -r
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l out -d 'Write every figure, its 95 % interval and the curves here (JSON, docs/noise.schema.json)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l kalibr -d 'Write Kalibr\'s imu.yaml here (each triad\'s largest axis)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand noise" -l rostopic -d 'The IMU topic the Kalibr file names' -r
complete -c memscal -n "__fish_memscal_using_subcommand noise" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c memscal -n "__fish_memscal_using_subcommand report" -l verify -d 'A verification result to include (`memscal verify --out`, or the wizard\'s .verify.json)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand report" -l tolerance -d 'Tolerances for the in-sample checks (TOML); the defaults are in docs/formats.md' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand report" -l out -d 'The certificate to write (HTML)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand report" -l db -d 'The calibration history: its writes of this calibration into a unit are shown' -r
complete -c memscal -n "__fish_memscal_using_subcommand report" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_using_subcommand history" -l since -d 'Only calibrations on or after this day (YYYY-MM-DD) or time (RFC 3339)' -r
complete -c memscal -n "__fish_memscal_using_subcommand history" -l db -d 'The history database: a SQLite file or a postgres:// URL [default: $MEMSCAL_DB, else history.sqlite in the user\'s data folder]' -r
complete -c memscal -n "__fish_memscal_using_subcommand history" -l csv -d 'A header and one row per calibration: who, when, hashes, every parameter and its 1σ'
complete -c memscal -n "__fish_memscal_using_subcommand history" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_using_subcommand device; and not __fish_seen_subcommand_from read write help" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_using_subcommand device; and not __fish_seen_subcommand_from read write help" -f -a "read" -d 'The calibration the unit holds now (its parameters or registers, in the file\'s units)'
complete -c memscal -n "__fish_memscal_using_subcommand device; and not __fish_seen_subcommand_from read write help" -f -a "write" -d 'Write a calibration into the unit: what it cannot hold said first, the values found saved to a backup, each write echoed, everything read back (--restore BACKUP puts a backup back)'
complete -c memscal -n "__fish_memscal_using_subcommand device; and not __fish_seen_subcommand_from read write help" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from read" -l port -d 'The unit\'s port: /dev/ttyACM0, /dev/serial/by-id/…, a pseudo-terminal' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from read" -l firmware -d 'ardupilot, px4, witmotion or memscal' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from read" -l imu -d 'The IMU: ArduPilot\'s instance (INS_ACC2* for 1), PX4\'s Nth sensor [default: 0; a restore: the backup\'s]' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from read" -l compass -d 'The compass a calibration\'s magnetometer goes into: ArduPilot\'s COMPASS_OFS{N+1}, PX4\'s Nth sensor (CAL_MAGk_ID)' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from read" -l accel-id -d 'PX4: the accelerometer\'s device ID (the slot whose CAL_ACCk_ID holds it is written)' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from read" -l gyro-id -d 'PX4: the gyroscope\'s device ID (CAL_GYROk_ID)' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from read" -l baud -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from read" -l reply-ms -d 'Each reply\'s timeout, ms (a lost reply is asked for again)' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from read" -l tries -d 'Attempts per request before the reply is given up (1 … 50)' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from read" -l out -d 'Also write what was read here (JSON)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from read" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l port -d 'The unit\'s port: /dev/ttyACM0, /dev/serial/by-id/…, a pseudo-terminal' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l firmware -d 'ardupilot, px4, witmotion or memscal' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l imu -d 'The IMU: ArduPilot\'s instance (INS_ACC2* for 1), PX4\'s Nth sensor [default: 0; a restore: the backup\'s]' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l compass -d 'The compass a calibration\'s magnetometer goes into: ArduPilot\'s COMPASS_OFS{N+1}, PX4\'s Nth sensor (CAL_MAGk_ID)' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l accel-id -d 'PX4: the accelerometer\'s device ID (the slot whose CAL_ACCk_ID holds it is written)' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l gyro-id -d 'PX4: the gyroscope\'s device ID (CAL_GYROk_ID)' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l baud -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l reply-ms -d 'Each reply\'s timeout, ms (a lost reply is asked for again)' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l tries -d 'Attempts per request before the reply is given up (1 … 50)' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l recording -d 'The calibration\'s recording: the values the board can hold are re-fitted on its segments' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l restore -d 'Put this backup (from an earlier write) back instead' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l backup -d 'Where the values found are saved before writing [default: beside the calibration, NAME.FIRMWARE-imuN-backup-TIME.json]' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l db -d 'The history database: a SQLite file, or postgres://user@host:port/dbname' -r
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l dry-run -d 'Say what would be written (and, with --port, what the unit holds now); write nothing'
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l on-top -d 'The calibration was fitted on this unit\'s corrected output (a flight controller\'s SCALED_IMU, a module\'s output): compose it with what the unit holds'
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l force-unit -d 'Write although the unit says it is another than the calibration\'s unit_serial (its memscal firmware serial, its board UID): on purpose, and recorded so in the history'
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -l no-history -d 'Do not record the write in the calibration history'
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from write" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from help" -f -a "read" -d 'The calibration the unit holds now (its parameters or registers, in the file\'s units)'
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from help" -f -a "write" -d 'Write a calibration into the unit: what it cannot hold said first, the values found saved to a backup, each write echoed, everything read back (--restore BACKUP puts a backup back)'
complete -c memscal -n "__fish_memscal_using_subcommand device; and __fish_seen_subcommand_from help" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
complete -c memscal -n "__fish_memscal_using_subcommand ports" -l baud -d 'The baud rate PORT is opened at' -r
complete -c memscal -n "__fish_memscal_using_subcommand ports" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_using_subcommand manpage" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_using_subcommand completions" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_using_subcommand import" -l topic -d 'The IMU topic (see `--list`) [default: the only one; PX4: the most samples]' -r
complete -c memscal -n "__fish_memscal_using_subcommand import" -l mag-topic -d 'The magnetometer\'s topic [default: the only one; PX4: sensor_mag of the same instance]' -r
complete -c memscal -n "__fish_memscal_using_subcommand import" -l instance -d 'A PX4 topic\'s instance (multi_id)' -r
complete -c memscal -n "__fish_memscal_using_subcommand import" -l format -d 'The format, instead of the one the file\'s first bytes say: ulog, dataflash, rosbag2, rosbag1 or mcap' -r
complete -c memscal -n "__fish_memscal_using_subcommand import" -l out -d 'The recording to write (memscal\'s CSV, times from the first sample)' -r -F
complete -c memscal -n "__fish_memscal_using_subcommand import" -l list -d 'List the topics with IMU or magnetometer data (rates, counts, instances, time span)'
complete -c memscal -n "__fish_memscal_using_subcommand import" -s h -l help -d 'Print help'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "gui" -d 'Open the wizard (the default with no subcommand)'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "simulate" -d 'Record a whole plan from the simulated IMU (a random unit, deterministic for a seed)'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "calibrate" -d 'Calibrate a unit over a serial port: wait for every planned pose and rate step, fit, write'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "fit" -d 'Fit a recording and write a calibration file'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "export" -d 'Write a memscal calibration file in another format (C header, imucal JSON) or again'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "apply" -d 'Apply a calibration (memscal or imucal JSON) to a recording: a corrected CSV, SI units'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "verify" -d 'Check a calibration on a fresh capture of the plan (a recording, or live with --port). Exit 0 when every check passes, 5 when one fails'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "noise" -d 'Noise figures of a long still recording: Allan deviation, white noise N, bias instability B, random walk K per axis; noise.json and Kalibr\'s imu.yaml'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "report" -d 'A unit\'s calibration certificate: one self-contained HTML page, printable on A4'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "history" -d 'A unit\'s calibrations from the history and what changed between them (or CSV)'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "device" -d 'The calibration held in the unit itself: read it, write one into it'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "ports" -d 'Every serial port (USB ids, serial number, driver, /dev/serial/by-id/ name) and what stands in the way: the group to join, a program holding it, brltty, an FTDI latency. Exit 1 when a port cannot be used as it is'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "manpage" -d 'Write the man pages into DIR (for packaging)'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "completions" -d 'Print the completion script for SHELL (bash, zsh, fish, elvish, powershell)'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "import" -d 'A flight log or a robot bag (PX4 ULog, ROS 2 MCAP or SQLite) as memscal\'s CSV, or `--list` what in it holds IMU or magnetometer data'
complete -c memscal -n "__fish_memscal_using_subcommand help; and not __fish_seen_subcommand_from gui simulate calibrate fit export apply verify noise report history device ports manpage completions import help" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
complete -c memscal -n "__fish_memscal_using_subcommand help; and __fish_seen_subcommand_from device" -f -a "read" -d 'The calibration the unit holds now (its parameters or registers, in the file\'s units)'
complete -c memscal -n "__fish_memscal_using_subcommand help; and __fish_seen_subcommand_from device" -f -a "write" -d 'Write a calibration into the unit: what it cannot hold said first, the values found saved to a backup, each write echoed, everything read back (--restore BACKUP puts a backup back)'
