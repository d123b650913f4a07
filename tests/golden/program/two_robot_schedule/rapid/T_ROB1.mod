MODULE T_ROB1
  ! dualweld_sim 0.1.0: scene golden_zhang2012, cell zhang2012
  ! ABB IRC5, RobotWare 6 RAPID with the MultiMove and Arc options
  ! torch robot ROB_1; its weld targets are in wobjPart, held by ROB_2 (T_ROB2.mod)
  ! weld targets within 0.05 mm and 0.1 deg of the planned seam; lengths in mm, angles in deg
  PERS tasks task_list{2} := [["T_ROB1"],["T_ROB2"]];
  VAR syncident sync_start;
  VAR syncident sync_on;
  VAR syncident sync_off;
  CONST speeddata vAir := [500,500,5000,1000];
  PERS tooldata tTorch := [TRUE,[[0,0,303],[0.923879533,0,-0.382683432,0]],[1,[0,0,50],[1,0,0,0],0,0,0]];
  PERS wobjdata wobjPart := [FALSE,FALSE,"ROB_2",[[100,0,410],[0.707106781,0.707106781,0,0]],[[0,0,0],[1,0,0,0]]];
  CONST speeddata vApproach := [50,500,5000,1000];
  ! process data (RobotWare 6 Arc): welddata [weld_speed mm/s, org_weld_speed,
  ! main_arc, org_arc]; arcdata [sched, mode, voltage V, wirefeed m/min, control,
  ! current A, ...] from the scene's [schedule] (0: not given, the power source's);
  ! seamdata: ign_move_delay = start dwell, fill_time = crater dwell (s), gas
  ! pre- and postflow 0 (the cell's, not planned); weavedata [shape, type, length,
  ! width, height, dwell_left, dwell_center, dwell_right (mm), ...]
  PERS seamdata seam1 := [0,0,[0,0,22.5,7.5,0,165,0,0,0],0.3,0,0,0,0,[0,0,0,0,0,0,0,0,0],0,0.5,[0,0,22.5,7.5,0,165,0,0,0],0,0,[0,0,0,0,0,0,0,0,0],0];
  PERS welddata weld1 := [12,0,[0,0,22.5,7.5,0,165,0,0,0],[0,0,0,0,0,0,0,0,0]];
  ! weave1: the scene's [weave]; not switched on (no \Weave): the targets follow the planned, woven torch path
  PERS weavedata weave1 := [1,0,10,4,0,1.2,0.6,1.2,0,0,0,0,0,0,0];
  ! vWeld: the TCP speed argument of the Arc instructions (RobotWare Arc moves at
  ! welddata's weld_speed while the arc burns)
  CONST speeddata vWeld := [12,500,5000,1000];
  CONST jointtarget j1 := [[5,-25,25,0,35,10],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget j2 := [[10,-20,30,5,40,15],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST robtarget p3 := [[736.9044,555.2516,-975.1103],[0.529024091,-0.810673835,0.103897843,0.228356479],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST robtarget p4 := [[1019.9403,555.2516,-630.0658],[0.539028698,-0.838011565,0.010455332,0.084115197],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST robtarget p5 := [[1167.8948,555.2516,-209.026],[0.53265519,-0.839886737,-0.083304859,-0.062681883],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget j6 := [[5,-25,25,0,35,10],[9E9,9E9,9E9,9E9,9E9,9E9]];

  PROC main()
    ConfL \On;
    ConfJ \On;
    PathAccLim TRUE \AccMax:=0.0375, TRUE \DecelMax:=0.0375;
    WaitSyncTask sync_start, task_list;
    SyncMoveOn sync_on, task_list;
    MoveAbsJ j1 \ID:=10, vAir \T:=0.1, fine, tTorch;
    MoveAbsJ j2 \ID:=20, vAir \T:=0.2, fine, tTorch;
    ArcLStart p3 \ID:=30, vApproach, seam1, weld1, fine, tTorch \WObj:=wobjPart;
    ArcCEnd p4, p5 \ID:=40, vWeld, seam1, weld1, fine, tTorch \WObj:=wobjPart;
    MoveAbsJ j6 \ID:=50, vAir \T:=0.2, fine, tTorch;
    SyncMoveOff sync_off;
  ENDPROC
ENDMODULE
